// The trainer: losses against hand-computed values, temperature direction, target updates,
// per-agent replay, the LLM reply parser on recorded replies, the LLM expert against a local
// endpoint (retries, cache, fallback), LibTorch <-> Eigen parity through the policy format, and
// small learning checks that fail if an update rule is wrong.
#include <gtest/gtest.h>

#include <set>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "hetuav/api/policy_file.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/client/sim.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/precoding/codebook.hpp"
#include "hetuav/train/config.hpp"
#include "hetuav/train/llm_expert.hpp"
#include "hetuav/train/pipeline.hpp"
#include "hetuav/train/replay.hpp"
#include "hetuav/train/sac.hpp"
// httplib.h last (resolv.h macros).
#include <httplib.h>

namespace fs = std::filesystem;
using namespace hetuav;
using namespace hetuav::train;
using nlohmann::json;

namespace {

constexpr double kLossTol = 1e-5;  // float32 arithmetic on O(1) numbers

Scenario paper() { return api::resolve_scenario("paper-4uav", fs::path(HETUAV_SCENARIOS_DIR)); }

json recorded(const std::string& name) {
  std::ifstream in(fs::path(HETUAV_TRAIN_TEST_DIR) / "llm_replies" / (name + ".json"));
  return json::parse(in);
}

ActorConfig tiny_net(int actions) {
  ActorConfig c;
  c.d_model = 16;
  c.heads = 2;
  c.layers = 1;
  c.feedforward = 32;
  c.mlp = {32};
  c.actions = actions;
  return c;
}

}  // namespace

TEST(Losses, SoftQTargetByHand) {
  // B = 2, A = 2. y_b = r_b + gamma (1 - d_b) sum_a p(a) [min(q1, q2)(a) - alpha log p(a)]
  const auto r = torch::tensor({1.0f, -0.5f});
  const auto d = torch::tensor({0.0f, 1.0f});
  const auto p = torch::tensor({{0.25f, 0.75f}, {0.5f, 0.5f}});
  const auto q1 = torch::tensor({{2.0f, 1.0f}, {3.0f, 4.0f}});
  const auto q2 = torch::tensor({{1.5f, 3.0f}, {0.0f, 0.0f}});
  const double alpha = 0.2, gamma = 0.9;
  const auto y = soft_q_target(r, d, p, p.log(), q1, q2, alpha, gamma);
  const double v0 = 0.25 * (1.5 - alpha * std::log(0.25)) + 0.75 * (1.0 - alpha * std::log(0.75));
  EXPECT_NEAR(y[0].item<double>(), 1.0 + gamma * v0, kLossTol);
  EXPECT_NEAR(y[1].item<double>(), -0.5, kLossTol);  // done: no bootstrap
}

TEST(Losses, BellmanAndCqlByHand) {
  const auto q = torch::tensor({{1.0f, 2.0f, 0.0f}, {0.5f, -1.0f, 3.0f}});
  const auto a = torch::tensor({1, 0}, torch::kLong);
  const auto y = torch::tensor({1.5f, 1.5f});
  // ((2 - 1.5)^2 + (0.5 - 1.5)^2) / 2
  EXPECT_NEAR(bellman_loss(q, a, y).item<double>(), (0.25 + 1.0) / 2.0, kLossTol);
  const double lse0 = std::log(std::exp(1.0) + std::exp(2.0) + std::exp(0.0));
  const double lse1 = std::log(std::exp(0.5) + std::exp(-1.0) + std::exp(3.0));
  EXPECT_NEAR(cql_regulariser(q, a).item<double>(), ((lse0 - 2.0) + (lse1 - 0.5)) / 2.0, kLossTol);
  // The regulariser is >= 0 and 0 only when the data action has all the mass.
  EXPECT_GT(cql_regulariser(q, a).item<double>(), 0.0);
}

TEST(Losses, ActorLossByHand) {
  const auto p = torch::tensor({{0.2f, 0.8f}});
  const auto q1 = torch::tensor({{1.0f, 2.0f}});
  const auto q2 = torch::tensor({{0.5f, 3.0f}});
  const double alpha = 0.1;
  const double want = 0.2 * (alpha * std::log(0.2) - 0.5) + 0.8 * (alpha * std::log(0.8) - 2.0);
  EXPECT_NEAR(actor_loss(p, p.log(), q1, q2, alpha).item<double>(), want, kLossTol);
}

TEST(Losses, TemperatureMovesTowardTheTargetEntropy) {
  // A sharp policy (entropy below the target) must raise alpha: d loss / d log_alpha < 0.
  const auto sharp = torch::tensor({{0.97f, 0.01f, 0.01f, 0.01f}});
  const auto flat = torch::tensor({{0.25f, 0.25f, 0.25f, 0.25f}});
  const double target = 0.5 * std::log(4.0);
  for (const auto& [probs, sign] : {std::pair{sharp, -1.0}, std::pair{flat, 1.0}}) {
    auto la = torch::zeros({1}, torch::requires_grad());
    temperature_loss(la, probs, probs.log(), target).backward();
    const double entropy = -(probs * probs.log()).sum().item<double>();
    EXPECT_NEAR(la.grad().item<double>(), entropy - target, kLossTol);
    EXPECT_GT(sign * la.grad().item<double>(), 0.0);
  }
}

TEST(Nets, SoftUpdateMovesByTau) {
  TokenNet a(tiny_net(5)), b(tiny_net(5));
  const auto before = a->named_parameters()["head.bias"].clone();
  const auto src = b->named_parameters()["head.bias"].clone();
  soft_update(a, b, 0.25);
  const auto after = a->named_parameters()["head.bias"];
  EXPECT_TRUE(torch::allclose(after, 0.75 * before + 0.25 * src, 1e-6, 1e-6));
  hard_update(a, b);
  EXPECT_TRUE(torch::equal(a->named_parameters()["head.bias"], src));
  // Eigen layout round trip: load_actor_weights inverts to_actor_weights.
  TokenNet c(tiny_net(5));
  load_actor_weights(c, to_actor_weights(b));
  for (const auto& p : b->named_parameters())
    EXPECT_TRUE(torch::equal(c->named_parameters()[p.key()], p.value())) << p.key();
}

// Parity: the same random-weight network in LibTorch and in the Eigen engine, over
// many observations with varying entity counts, agree within 1e-5 relative.
TEST(Parity, EigenMatchesLibTorchOverRandomObservations) {
  torch::manual_seed(11);
  ActorConfig cfg;  // the paper's actor
  TokenNet net(cfg);
  // Non-trivial LayerNorm parameters so every weight matters.
  {
    torch::NoGradGuard ng;
    for (auto& p : net->named_parameters())
      if (p.key().find("norm") != std::string::npos)
        p.value().add_(0.1 * torch::randn_like(p.value()));
  }
  auto weights = std::make_shared<const ActorWeights>(to_actor_weights(net));
  ActorNetwork eigen(weights);
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> count(1, 60), type(1, 3);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  double worst = 0.0;
  torch::NoGradGuard ng;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = count(rng);
    TokenMatrix tok = TokenMatrix::Zero(n, kTokenFeatures);
    tok(0, 0) = 1.0f;
    for (int r = 1; r < n; ++r) tok(r, type(rng)) = 1.0f;
    for (int r = 0; r < n; ++r)
      for (int c = 4; c < kTokenFeatures; ++c) tok(r, c) = U(rng);
    const auto ref = net->forward(tokens_tensor(tok))[0].to(torch::kFloat64);
    VecF out;
    eigen.logits(tok, out);
    for (int i = 0; i < cfg.actions; ++i) {
      const double r = ref[i].item<double>();
      worst = std::max(worst, std::abs(out[i] - r) / std::max(1.0, std::abs(r)));
    }
  }
  std::printf("max relative logit difference Eigen vs LibTorch over 200 observations: %.2e\n",
              worst);
  EXPECT_LE(worst, 1e-5);
}

TEST(Parity, ExportedPolicyLoadsAndCarriesLibTorchTestVectors) {
  torch::manual_seed(5);
  TokenNet net{ActorConfig{}};
  api::PolicyExport p;
  p.name = "parity-test";
  p.version = "0.0.1";
  p.scenario = "paper-4uav";
  p.speed_levels_mps = ActionSpace(ModelParams{}).speed_levels();
  p.uav_agent = {0, 0};
  p.agents.push_back(to_actor_weights(net));
  const Scenario sc = paper();
  api::PolicyExport::TestVector tv;
  encode_observation(swarm_state(sc, {sc.uavs[0].position, sc.uavs[1].position, sc.uavs[2].position,
                                      sc.uavs[3].position}),
                     1, tv.tokens);
  torch::NoGradGuard ng;
  const auto l = net->forward(tokens_tensor(tv.tokens))[0].contiguous();
  tv.logits.assign(l.data_ptr<float>(), l.data_ptr<float>() + l.numel());
  p.test_vectors.push_back(tv);
  const fs::path dir = fs::temp_directory_path() / "hetuav-parity-export";
  fs::remove_all(dir);
  const auto manifest = api::write_policy(dir, p);
  const api::Policy loaded = api::load_policy(manifest);
  EXPECT_EQ(loaded.name, "parity-test");
  EXPECT_EQ(loaded.agents.size(), 1u);
  // A logit the engine does not reproduce is refused.
  p.test_vectors[0].logits[3] += 1.0f;
  api::write_policy(dir, p);
  EXPECT_THROW(api::load_policy(manifest), api::PolicyError);
}

TEST(Replay, EachAgentGetsItsOwnTransitions) {
  const Scenario sc = paper();
  const int K = static_cast<int>(sc.uavs.size());
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  std::vector<ReplayBuffer> buffers;
  for (int k = 0; k < K; ++k) buffers.emplace_back(8, n, kTokenFeatures);
  Transition t;
  for (const auto& u : sc.uavs) t.positions.push_back(u.position);
  t.next_positions = t.positions;
  t.actions = {3, 7, 11, 19};
  t.rewards = {0.1, 0.2, 0.3, 0.4};
  push_transitions(sc, t, buffers);
  std::mt19937_64 rng(1);
  for (int k = 0; k < K; ++k) {
    ASSERT_EQ(buffers[k].size(), 1);
    const Batch b = buffers[k].sample(4, rng);
    EXPECT_TRUE((b.a == t.actions[k]).all().item<bool>()) << "agent " << k;
    EXPECT_NEAR(b.r[0].item<double>(), t.rewards[k], 1e-6);
    // The self token holds this UAV's own normalised position.
    EXPECT_NEAR(b.s[0][0][4].item<double>(), sc.uavs[k].position.x() / sc.params.area_m, 1e-6);
  }
}

// v2 replay: s reads the moves that led to it, s' the moves taken (UAV 1's velocity column).
TEST(Replay, V2TransitionsCarryThePreviousAndTheTakenMoves) {
  const Scenario sc = paper();
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  const TokenLayout v2 = TokenLayout::of(TokenVersion::kV2, sc.params);
  std::vector<ReplayBuffer> buffers;
  for (std::size_t k = 0; k < sc.uavs.size(); ++k) buffers.emplace_back(4, n, kTokenFeaturesV2);
  Transition t;
  for (const auto& u : sc.uavs) t.positions.push_back(u.position);
  t.next_positions = t.positions;
  const ActionSpace space(sc.params);
  const int top_east = space.encode(4, Direction::kPlusX),
            top_west = space.encode(4, Direction::kMinusX);
  t.previous_actions = {4, top_east, 4, 4};
  t.actions = {4, top_west, 4, 4};
  t.rewards = {0, 0, 0, 0};
  push_transitions(sc, t, buffers, v2);
  std::mt19937_64 rng(1);
  const Batch b = buffers[1].sample(1, rng);
  EXPECT_EQ(b.s.size(2), kTokenFeaturesV2);
  EXPECT_NEAR(b.s[0][0][10].item<double>(), 1.0, 1e-6);    // UAV 1 came east at the top speed
  EXPECT_NEAR(b.s2[0][0][10].item<double>(), -1.0, 1e-6);  // and then went west
  // v1 buffers ignore the moves.
  std::vector<ReplayBuffer> v1;
  for (std::size_t k = 0; k < sc.uavs.size(); ++k) v1.emplace_back(4, n, kTokenFeatures);
  push_transitions(sc, t, v1);
  EXPECT_EQ(v1[1].sample(1, rng).s.size(2), kTokenFeatures);
}

TEST(Replay, OneSharedBufferTakesEveryAgentsTransition) {
  const Scenario sc = paper();
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  Transition t;
  for (const auto& u : sc.uavs) t.positions.push_back(u.position);
  t.next_positions = t.positions;
  t.actions = {3, 7, 11, 19};
  t.rewards = {0.1, 0.2, 0.3, 0.4};
  std::vector<ReplayBuffer> shared;
  shared.emplace_back(16, n, kTokenFeatures);
  push_transitions(sc, t, shared);
  ASSERT_EQ(shared[0].size(), 4);
  std::mt19937_64 rng(3);
  const Batch b = shared[0].sample(64, rng);
  std::set<int> actions;
  for (int i = 0; i < 64; ++i) actions.insert(b.a[i].item<int>());
  EXPECT_EQ(actions, (std::set<int>{3, 7, 11, 19}));
  std::vector<ReplayBuffer> two;
  two.emplace_back(16, n, kTokenFeatures);
  two.emplace_back(16, n, kTokenFeatures);
  EXPECT_THROW(push_transitions(sc, t, two), std::invalid_argument);
}

TEST(Replay, DatasetRoundTripAndMalformedLines) {
  const fs::path f = fs::temp_directory_path() / "hetuav-dataset-test.jsonl";
  {
    std::ofstream out(f);
    write_dataset_header(out, {"paper-4uav", "heuristic", "mrt", 2});
    Transition t;
    t.positions = {Vec2(1, 2), Vec2(3, 4)};
    t.next_positions = {Vec2(5, 6), Vec2(7, 8)};
    t.actions = {1, 2};
    t.rewards = {0.5, -0.5};
    t.done = true;
    write_transition(out, t);
  }
  DatasetHeader h;
  const auto rows = read_dataset(f, &h, 2);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(h.source, "heuristic");
  EXPECT_EQ(rows[0].next_positions[1], Vec2(7, 8));
  EXPECT_TRUE(rows[0].done);
  EXPECT_THROW(read_dataset(f, nullptr, 4), std::runtime_error);  // wrong UAV count
  {
    std::ofstream out(f, std::ios::app);
    out << R"({"episode":0,"seed":1,"slot":1,"positions":[[1,2]],"actions":[1],"rewards":[0],)"
        << R"("next_positions":[[1,2]],"done":false})"
        << "\n";
  }
  try {
    read_dataset(f, nullptr, 2);
    FAIL() << "a short per-UAV list must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
}

TEST(LlmParser, RecordedReplies) {
  const ActionSpace space(ModelParams{});
  auto parse = [&](const std::string& name) {
    return parse_llm_actions(recorded(name).at("content").get<std::string>(), 4, space);
  };
  // The reasoning holds an earlier ACTIONS guess; only the answer is parsed.
  EXPECT_EQ(parse("good_list").actions, (std::vector<int>{13, 15, 4, 11}));
  EXPECT_EQ(
      parse("good_per_uav").actions,
      (std::vector<int>{space.encode(3, Direction::kPlusX), space.encode(3, Direction::kPlusY),
                        space.encode(0, Direction::kStill), space.encode(2, Direction::kMinusY)}));
  EXPECT_NE(parse("wrong_count").error.find("expected 4 actions"), std::string::npos);
  EXPECT_NE(parse("out_of_range").error.find("action 31 outside 0..24"), std::string::npos);
  EXPECT_NE(parse("not_integers").error.find("other than integers"), std::string::npos);
  EXPECT_NE(parse("prose_only").error.find("no 'ACTIONS"), std::string::npos);
  EXPECT_NE(parse("missing_uav").error.find("no action for UAV 2"), std::string::npos);
  // Several lists: the last one counts.
  EXPECT_EQ(
      parse_llm_actions("ACTIONS: [1,1,1,1]\nrevised:\nACTIONS: [2, 2, 2, 2]", 4, space).actions,
      (std::vector<int>{2, 2, 2, 2}));
}

TEST(LlmParser, PromptHasTheStateAndTheAnswerFormat) {
  const Scenario sc = paper();
  std::vector<Vec2> pos;
  for (const auto& u : sc.uavs) pos.push_back(u.position);
  const std::string p = build_prompt(sc, pos, 7);
  for (const char* needle :
       {"Slot 7 of 40", "ACTIONS: [a_0, a_1, ..., a_3]", "UAV 1: coverage radius 75.0 m",
        "index = speed_level * 5 + direction", "Eves (x, y in m)"})
    EXPECT_NE(p.find(needle), std::string::npos) << needle;
  EXPECT_EQ(p, build_prompt(sc, pos, 7));  // deterministic: the cache key depends on it
}

namespace {
/// A local OpenAI-compatible endpoint replaying recorded replies in order (the last repeats).
class ReplayEndpoint {
 public:
  explicit ReplayEndpoint(std::vector<std::string> names, int fail_first = 0)
      : names_(std::move(names)), fail_first_(fail_first) {
    server_.Post("/v1/chat/completions",
                 [this](const httplib::Request& req, httplib::Response& res) {
                   const json body = json::parse(req.body);
                   requests_.push_back(body);
                   if (static_cast<int>(requests_.size()) <= fail_first_) {
                     res.status = 503;
                     res.set_content("{}", "application/json");
                     return;
                   }
                   const std::size_t i = std::min(served_++, names_.size() - 1);
                   const json r = recorded(names_[i]);
                   json message = {{"role", "assistant"},
                                   {"reasoning_content", r.at("reasoning_content")},
                                   {"content", r.at("content")}};
                   json choice = json::object();
                   choice["message"] = message;
                   json reply = json::object();
                   reply["choices"] = json::array({choice});
                   res.set_content(reply.dump(), "application/json");
                 });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  ~ReplayEndpoint() {
    server_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  std::vector<json> requests_;

 private:
  httplib::Server server_;
  std::vector<std::string> names_;
  int fail_first_;
  std::size_t served_ = 0;
  int port_ = 0;
  std::thread thread_;
};

LlmOptions local(const ReplayEndpoint& ep, const fs::path& cache) {
  LlmOptions o;
  o.base_url = ep.url();
  o.cache_dir = cache.string();
  o.http_retries = 2;
  o.backoff_ms = 10;
  return o;
}
}  // namespace

TEST(LlmExpertTest, RetriesAfterAnUnparsableAnswerAndCachesReplies) {
  const Scenario sc = paper();
  std::vector<Vec2> pos;
  for (const auto& u : sc.uavs) pos.push_back(u.position);
  const fs::path cache = fs::temp_directory_path() / "hetuav-llm-cache-test";
  fs::remove_all(cache);
  {
    ReplayEndpoint ep({"prose_only", "good_list"});
    LlmExpert llm(sc, local(ep, cache));
    const auto d = llm.act(pos, 0);
    EXPECT_EQ(d.actions, (std::vector<int>{13, 15, 4, 11}));
    EXPECT_EQ(d.attempts, 2);
    EXPECT_FALSE(d.fallback);
    EXPECT_NE(d.reasoning.find("largest capacity"), std::string::npos);
    ASSERT_EQ(ep.requests_.size(), 2u);
    EXPECT_EQ(ep.requests_[0].at("model"), "deepseek-reasoner");
    EXPECT_EQ(ep.requests_[0].at("temperature"), 0.0);
    EXPECT_EQ(ep.requests_[0].at("top_p"), 0.95);
    EXPECT_EQ(ep.requests_[0].at("max_tokens"), 16384);
    // The re-ask says what was wrong.
    EXPECT_NE(
        ep.requests_[1]["messages"][0]["content"].get<std::string>().find("could not be used"),
        std::string::npos);
  }
  // Rebuilt from the cache alone: no endpoint at all.
  LlmOptions offline;
  offline.cache_dir = cache.string();
  offline.cache_only = true;
  LlmExpert again(sc, offline);
  const auto d = again.act(pos, 0);
  EXPECT_EQ(d.actions, (std::vector<int>{13, 15, 4, 11}));
  EXPECT_EQ(d.cached, 2);
  // A prompt never asked is a clear cache miss.
  EXPECT_THROW(again.act(pos, 1), std::runtime_error);
}

TEST(LlmExpertTest, FallsBackToTheHeuristicWhenNoAnswerParses) {
  const Scenario sc = paper();
  std::vector<Vec2> pos;
  for (const auto& u : sc.uavs) pos.push_back(u.position);
  ReplayEndpoint ep({"out_of_range"});
  LlmExpert llm(sc, local(ep, {}));
  const auto d = llm.act(pos, 0);
  EXPECT_TRUE(d.fallback);
  EXPECT_EQ(d.attempts, 3);  // 1 + parse_retries (2)
  EXPECT_EQ(d.actions, HeuristicExpert(sc).act(pos));
  EXPECT_NE(d.error.find("outside"), std::string::npos);
}

TEST(LlmExpertTest, HttpErrorsAreRetriedThenReported) {
  const Scenario sc = paper();
  std::vector<Vec2> pos;
  for (const auto& u : sc.uavs) pos.push_back(u.position);
  {
    ReplayEndpoint ep({"good_list"}, 2);  // two 503s, then an answer
    LlmExpert llm(sc, local(ep, {}));
    EXPECT_EQ(llm.act(pos, 0).actions, (std::vector<int>{13, 15, 4, 11}));
    EXPECT_EQ(ep.requests_.size(), 3u);
  }
  ReplayEndpoint down({"good_list"}, 100);
  LlmExpert llm(sc, local(down, {}));
  try {
    llm.act(pos, 0);
    FAIL() << "an endpoint that always fails must be reported";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("HTTP 503"), std::string::npos) << e.what();
  }
}

// Learning checks (tiny networks, fast): each fails if its update rule is broken.
TEST(Learning, DistillationImitatesTheExpert) {
  // Heuristic-expert actions for UAV 0 at random positions (the others at their start),
  // rewards 0: the CQL term alone must make the actor pick the dataset's action.
  torch::set_num_threads(1);
  const Scenario sc = paper();
  const HeuristicExpert expert(sc);
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  ReplayBuffer buf(200, n, kTokenFeatures);
  std::vector<Vec2> pos;
  for (const auto& u : sc.uavs) pos.push_back(u.position);
  std::mt19937_64 place(7);
  std::uniform_real_distribution<double> U(0.0, sc.params.area_m);
  TokenMatrix s;
  for (int t = 0; t < 200; ++t) {
    pos[0] = Vec2(U(place), U(place));
    const auto acts = expert.act(pos);
    encode_observation(swarm_state(sc, pos), 0, s);
    buf.push(s, acts[0], 0.0, s, false);
  }
  torch::manual_seed(1);
  SacConfig cfg;
  cfg.actor = tiny_net(25);
  cfg.critic = tiny_net(25);
  cfg.lr_actor = cfg.lr_critic = 3e-3;
  SacAgent agent(cfg);
  std::mt19937_64 rng(2);
  const double before = agent.update(buf.sample(64, rng), 1.0, false).agreement;
  // Agreement is measured per batch of 64; the mean over the last 50 updates is the figure
  // (one batch alone moved by +-0.05 between machines with the same seeds).
  double after = 0.0;
  constexpr int kUpdates = 400, kMeasured = 50;
  for (int u = 0; u < kUpdates; ++u) {
    const double a = agent.update(buf.sample(64, rng), 1.0, false).agreement;
    if (u >= kUpdates - kMeasured) after += a / kMeasured;
  }
  std::printf("agreement with the expert: %.2f -> %.2f\n", before, after);
  EXPECT_GE(after, 0.8);
}

// Training acts as /v1/plan serves: among the safe actions only (greedy and sampled, movement
// heads and coupled movement x codebook heads).
TEST(Sac, ActPicksOnlyAllowedActions) {
  torch::manual_seed(2);
  for (const int per_move : {1, 6}) {
    SacConfig cfg;
    cfg.actor = tiny_net(25 * per_move);
    cfg.critic = tiny_net(25 * per_move);
    SacAgent agent(cfg);
    TokenMatrix s = TokenMatrix::Random(3, kTokenFeatures);
    torch::Generator gen = at::detail::createCPUGenerator(11);
    std::mt19937_64 rng(per_move);
    for (int trial = 0; trial < 60; ++trial) {
      std::vector<char> allowed(25, 0);
      for (auto& a : allowed) a = static_cast<char>(rng() % 4 == 0);
      allowed[rng() % 25] = 1;
      for (const bool greedy : {true, false}) {
        const int a = agent.act(s, greedy, gen, &allowed);
        ASSERT_GE(a, 0);
        ASSERT_LT(a, 25 * per_move);
        EXPECT_TRUE(allowed[static_cast<std::size_t>(a / per_move)]) << a << " " << greedy;
      }
    }
  }
}

TEST(Learning, OnlineSacFindsTheRewardingAction) {
  // One state, 5 actions, reward 1 for action 3 and 0 otherwise, episodes of one step: the
  // greedy action must become 3 and the temperature must adapt (it starts far above target).
  torch::set_num_threads(1);
  torch::manual_seed(4);
  SacConfig cfg;
  cfg.actor = tiny_net(5);
  cfg.critic = tiny_net(5);
  cfg.lr_actor = cfg.lr_critic = 3e-3;
  cfg.lr_alpha = 1e-2;
  cfg.alpha_init = 1.0;
  cfg.target_entropy_ratio = 0.3;
  SacAgent agent(cfg);
  TokenMatrix s = TokenMatrix::Zero(2, kTokenFeatures);
  s(0, 0) = 1;
  s(1, 2) = 1;
  s(1, 4) = 0.3f;
  ReplayBuffer buf(500, 2, kTokenFeatures);
  torch::Generator gen = at::detail::createCPUGenerator(9);
  std::mt19937_64 rng(3);
  for (int step = 0; step < 400; ++step) {
    const int a = agent.act(s, false, gen);
    buf.push(s, a, a == 3 ? 1.0 : 0.0, s, true);
    if (buf.size() >= 32) agent.update(buf.sample(32, rng), 0.0, true);
  }
  EXPECT_EQ(agent.act(s, true, gen), 3);
  EXPECT_LT(agent.alpha(), 1.0);
}

TEST(Config, PresetsAndErrors) {
  const TrainConfig paper_cfg = load_config(json::object(), "paper");
  EXPECT_EQ(paper_cfg.distill_updates, 500);
  EXPECT_EQ(paper_cfg.distill_batch, 512);
  EXPECT_EQ(paper_cfg.adapt_batch, 1024);
  EXPECT_EQ(paper_cfg.adapt_episodes, 5000);
  EXPECT_EQ(paper_cfg.expert_episodes, 250);
  EXPECT_DOUBLE_EQ(paper_cfg.sac.lr_actor, 5e-4);
  EXPECT_DOUBLE_EQ(paper_cfg.sac.gamma, 0.99);
  EXPECT_EQ(paper_cfg.sac.critic.layers, 3);
  const TrainConfig budget = load_config(json{{"distill", {{"updates", 7}}}});
  EXPECT_EQ(budget.preset, "budget");
  EXPECT_EQ(budget.distill_updates, 7);
  auto error_of = [](const json& j) {
    try {
      load_config(j);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of({{"sac", {{"gamma", 1.5}}}}).find("sac.gamma"), std::string::npos);
  EXPECT_NE(error_of({{"collect", {{"expert", "oracle"}}}}).find("collect.expert"),
            std::string::npos);
  EXPECT_NE(error_of({{"adapt", {{"batch", "big"}}}}).find("configuration"), std::string::npos);
  EXPECT_NE(error_of({{"preset", "huge"}}).find("unknown preset"), std::string::npos);
  // A misspelt key is refused with its path, at any depth.
  EXPECT_NE(error_of({{"adapt", {{"episodez", 3}}}}).find("unknown key adapt.episodez"),
            std::string::npos);
  EXPECT_NE(error_of({{"sac", {{"critic", {{"layerz", 2}}}}}}).find("sac.critic.layerz"),
            std::string::npos);
  EXPECT_NE(error_of({{"outdir", "x"}}).find("unknown key outdir"), std::string::npos);
  // The sections mapped by nlohmann's macros round-trip.
  const TrainConfig tuned = load_config(json{{"sac", {{"tau", 0.01}, {"critic", {{"heads", 2}}}}},
                                             {"collect", {{"llm", {{"top_p", 0.5}}}}}});
  EXPECT_DOUBLE_EQ(tuned.sac.tau, 0.01);
  EXPECT_EQ(tuned.sac.critic.heads, 2);
  EXPECT_EQ(tuned.sac.critic.layers, 1);  // the budget preset's
  EXPECT_DOUBLE_EQ(tuned.llm.top_p, 0.5);
  EXPECT_EQ(load_config(to_json(tuned)).sac.critic.heads, 2);
}

// The pipeline end to end on tiny networks and the matched filter (fast): an LLM expert served
// by a local endpoint collects, CQL distils, online ISAC runs and resumes from its checkpoint,
// the export loads (its LibTorch test vectors checked on the Eigen engine).
TEST(Pipeline, LlmCollectDistillAdaptResumeExport) {
  torch::set_num_threads(1);
  ReplayEndpoint ep({"good_list"});
  const fs::path out = fs::temp_directory_path() / "hetuav-pipeline-test";
  fs::remove_all(out);
  json cfg = {{"out", out.string()},
              {"precoder", {{"method", "mrt"}}},
              {"collect",
               {{"expert", "llm"},
                {"episodes", 1},
                {"epsilon", 0.0},
                {"llm", {{"base_url", ep.url()}, {"cache_dir", (out / "cache").string()}}}}},
              {"distill", {{"updates", 5}, {"batch", 8}}},
              {"adapt", {{"episodes", 1}, {"batch", 8}, {"buffer", 200}, {"checkpoint_every", 1}}}};
  const json tiny = {{"d_model", 16},     {"heads", 2},  {"layers", 1},
                     {"feedforward", 32}, {"mlp", {32}}, {"actions", 25}};
  cfg["sac"] = {{"actor", tiny}, {"critic", tiny}};
  std::ostringstream log;
  TrainConfig c = load_config(cfg);
  collect(c, log);
  DatasetHeader h;
  const auto rows = read_dataset(out / "dataset.jsonl", &h, 4);
  EXPECT_EQ(h.source, "llm:deepseek-reasoner");
  ASSERT_EQ(rows.size(), 40u);
  for (const auto& t : rows) EXPECT_EQ(t.actions, (std::vector<int>{13, 15, 4, 11}));
  std::ifstream llm_log(out / "llm-log.jsonl");
  int lines = 0;
  for (std::string line; std::getline(llm_log, line);) ++lines;
  EXPECT_EQ(lines, 40);
  distill(c, log);
  adapt(c, "guided", log);
  cfg["adapt"]["episodes"] = 2;
  c = load_config(cfg);
  adapt(c, "guided", log);
  EXPECT_NE(log.str().find("resuming at episode 1"), std::string::npos) << log.str();
  std::ifstream csv(out / "guided" / "adapt.csv");
  int csv_lines = 0;
  for (std::string line; std::getline(csv, line);) ++csv_lines;
  EXPECT_EQ(csv_lines, 3);  // header + 2 episodes, the second after the resume
  const auto manifest = export_policy(c, out / "guided" / "checkpoint.pt", "pipeline-test", log);
  const api::Policy p = api::load_policy(manifest);
  EXPECT_EQ(p.agents.size(), 4u);
  EXPECT_EQ(p.config.d_model, 16);

  // MASAC-S2DC: one buffer of 4 x capacity holding all four UAVs' 40 transitions each.
  cfg["adapt"]["episodes"] = 1;
  c = load_config(cfg);
  adapt(c, "masac", log);
  torch::serialize::InputArchive ar;
  ar.load_from((out / "masac" / "checkpoint.pt").string());
  torch::serialize::InputArchive b0, b1;
  ASSERT_TRUE(ar.try_read("buffer0", b0));
  EXPECT_FALSE(ar.try_read("buffer1", b1));
  const Scenario sc = paper();
  ReplayBuffer shared(4 * 200, static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size()),
                      kTokenFeatures);
  shared.load(b0);
  EXPECT_EQ(shared.size(), 4 * 40);
  EXPECT_EQ(shared.capacity(), 4 * 200);

  // Coupled ISAC: the agents pick movement x codebook entry (150 actions), no S2DC; its greedy
  // evaluation writes the harness's summary; exported, it is a coupled policy that hetuav-sim
  // serves (its precoding choices from /v1/plan's answer) with the same episode.
  adapt(c, "isac-coupled", log);
  eval_coupled(c, "isac-coupled", {30}, log);
  std::ifstream sj(out / "eval" / "isac-coupled" / "summary.json");
  const auto js = nlohmann::json::parse(sj);
  ASSERT_EQ(js.at("runs").size(), 1u);
  EXPECT_EQ(js["runs"][0]["method"], "isac-coupled");
  EXPECT_EQ(js["runs"][0]["slots"], 40);
  const auto coupled = export_policy(c, out / "isac-coupled" / "checkpoint.pt", "coupled", log);
  const api::Policy cp = api::load_policy(coupled);
  EXPECT_EQ(cp.codebook, kCodebookSize);
  EXPECT_EQ(cp.config.actions, 25 * kCodebookSize);
  client::SimOptions so;
  so.scenario = "paper-4uav";
  so.scenarios_dir = HETUAV_SCENARIOS_DIR;
  so.seeds = {30};
  so.methods = {"policy:coupled"};
  so.policies_dir = (out / "policies").string();
  so.out_dir = (out / "sim-coupled").string();
  so.progress = false;
  std::ostringstream sim_log;
  const auto runs = client::run_sim(so, sim_log);
  ASSERT_EQ(runs.size(), 1u);
  // The same greedy episode: LibTorch's argmax in the trainer, the Eigen engine's in the service.
  constexpr double kSameEpisode = 1e-9;
  EXPECT_NEAR(runs[0].cumulative_secrecy_bps_hz,
              js["runs"][0]["cumulative_secrecy_bps_hz"].get<double>(), kSameEpisode);
  EXPECT_NEAR(runs[0].energy_j, js["runs"][0]["energy_j"].get<double>(), kSameEpisode * 1e3);
  std::ifstream sim_rows(out / "sim-coupled" / "policy-coupled-seed30.jsonl");
  std::string first;
  ASSERT_TRUE(std::getline(sim_rows, first));
  EXPECT_EQ(json::parse(first).at("precoder"), "codebook");
}

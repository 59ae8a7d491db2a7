// Observation encoding, the Eigen actor against the independent NumPy reference (embedded as
// test vectors by scripts/py/make_policy.py), the policy loader's refusals, and /v1/plan.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hetuav/api/client_json.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/policy_file.hpp"
#include "hetuav/model/scenario.hpp"
#include "hetuav/precoding/codebook.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kDir = fs::path(HETUAV_TEST_POLICY_DIR);
const fs::path kManifest = kDir / "testpol.json";
// A coupled policy (movement x the 6-entry precoding codebook, 150 actions) from the same
// NumPy reference.
const fs::path kCoupledManifest = fs::path(HETUAV_TEST_POLICY_DIR "-coupled") / "cbpol.json";
// A v2 policy (hetuav-tokens-v2, 15 features) from the same reference.
const fs::path kV2Manifest = fs::path(HETUAV_TEST_POLICY_DIR "-v2") / "v2pol.json";

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void spit(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

TEST(Observation, TokensFollowTheDocumentedLayout) {
  hetuav::SwarmState s;
  s.area_m = 400;
  s.uav_positions = {{100, 200}, {140, 170}};
  s.coverage_m = {50, 80};
  s.capacity = {4, 8};
  s.gts = {{120, 220}};
  s.eves = {{0, 0}};
  hetuav::TokenMatrix t;
  hetuav::encode_observation(s, 0, t);
  ASSERT_EQ(t.rows(), 4);
  ASSERT_EQ(t.cols(), 8);
  // self: type 0, own position / D, coverage / D, capacity / 16
  EXPECT_FLOAT_EQ(t(0, 0), 1);
  EXPECT_FLOAT_EQ(t(0, 4), 0.25f);
  EXPECT_FLOAT_EQ(t(0, 5), 0.5f);
  EXPECT_FLOAT_EQ(t(0, 6), 0.125f);
  EXPECT_FLOAT_EQ(t(0, 7), 0.25f);
  // other UAV: (u_0 - u_1) / D = (-40, 30) / 400
  EXPECT_FLOAT_EQ(t(1, 1), 1);
  EXPECT_FLOAT_EQ(t(1, 4), -0.1f);
  EXPECT_FLOAT_EQ(t(1, 5), 0.075f);
  EXPECT_FLOAT_EQ(t(1, 6), 0.2f);
  EXPECT_FLOAT_EQ(t(1, 7), 0.5f);
  // GT and Eve: relative position, no attributes
  EXPECT_FLOAT_EQ(t(2, 2), 1);
  EXPECT_FLOAT_EQ(t(2, 4), -0.05f);
  EXPECT_FLOAT_EQ(t(2, 6), 0);
  EXPECT_FLOAT_EQ(t(3, 3), 1);
  EXPECT_FLOAT_EQ(t(3, 4), 0.25f);
}

// v2 by hand: UAV 0 at (100, 200), C 50, N 1; UAV 1 at (140, 170), C 80, N 8, its previous
// move +x at the top speed; GTs at (120, 220) (28 m from UAV 0), (150, 170) (10 m from UAV 1)
// and (300, 300); an Eve at (110, 200). Claims: UAV 1 (8 x 80 = 640 > 50) goes first and takes
// all three GTs, up to its capacity.
TEST(Observation, V2TokensFollowTheDocumentedLayout) {
  hetuav::SwarmState s;
  s.area_m = 400;
  s.uav_positions = {{100, 200}, {140, 170}};
  s.coverage_m = {50, 80};
  s.capacity = {1, 8};
  s.gts = {{120, 220}, {150, 170}, {300, 300}};
  s.eves = {{110, 200}};
  s.previous_velocity_mps = {{0, 0}, {25, 0}};
  hetuav::TokenLayout v2;
  v2.version = hetuav::TokenVersion::kV2;
  v2.speed_scale_mps = 25;
  hetuav::TokenMatrix t, t1;
  hetuav::encode_observation(s, 0, t, v2);
  hetuav::encode_observation(s, 0, t1);
  ASSERT_EQ(t.rows(), 6);
  ASSERT_EQ(t.cols(), 15);
  EXPECT_EQ(t.leftCols(8), t1) << "v2 begins with v1's columns";
  // self: no offset, hovered, no flags
  for (int c = 8; c < 15; ++c) EXPECT_FLOAT_EQ(t(0, c), 0) << c;
  // other UAV: (u_0 - u_1) / C_0 = (-40, 30) / 50; its velocity (25, 0) / 25
  EXPECT_FLOAT_EQ(t(1, 8), -0.8f);
  EXPECT_FLOAT_EQ(t(1, 9), 0.6f);
  EXPECT_FLOAT_EQ(t(1, 10), 1.0f);
  EXPECT_FLOAT_EQ(t(1, 11), 0.0f);
  // GT 0: (-20, -20) / 50, claimed by UAV 1, within UAV 0's 50 m
  EXPECT_FLOAT_EQ(t(2, 8), -0.4f);
  EXPECT_FLOAT_EQ(t(2, 9), -0.4f);
  EXPECT_FLOAT_EQ(t(2, 12), 0);
  EXPECT_FLOAT_EQ(t(2, 13), 1);
  EXPECT_FLOAT_EQ(t(2, 14), 1);
  // GT 1: (-50, 30) / 50 = (-1, 0.6), claimed by UAV 1, 58 m away: outside
  EXPECT_FLOAT_EQ(t(3, 8), -1.0f);
  EXPECT_FLOAT_EQ(t(3, 9), 0.6f);
  EXPECT_FLOAT_EQ(t(3, 13), 1);
  EXPECT_FLOAT_EQ(t(3, 14), 0);
  // GT 2: (-200, -100) / 50 = (-4, -2), outside
  EXPECT_FLOAT_EQ(t(4, 8), -4.0f);
  EXPECT_FLOAT_EQ(t(4, 9), -2.0f);
  EXPECT_FLOAT_EQ(t(4, 14), 0);
  // Eve: (-10, 0) / 50, within; Eves are never claimed
  EXPECT_FLOAT_EQ(t(5, 8), -0.2f);
  EXPECT_FLOAT_EQ(t(5, 14), 1);
  EXPECT_FLOAT_EQ(t(5, 12) + t(5, 13), 0);
  // From UAV 1: its own velocity, UAV 0 hovered; GTs claimed by itself; offsets clipped at 8
  // radii: GT 2 is (-160, -130) / 80 = (-2, -1.625).
  hetuav::encode_observation(s, 1, t, v2);
  EXPECT_FLOAT_EQ(t(0, 10), 1.0f);
  EXPECT_FLOAT_EQ(t(1, 10), 0.0f);
  for (int r = 2; r < 5; ++r) {
    EXPECT_FLOAT_EQ(t(r, 12), 1) << r;
    EXPECT_FLOAT_EQ(t(r, 13), 0) << r;
  }
  EXPECT_FLOAT_EQ(t(4, 8), -2.0f);
  EXPECT_FLOAT_EQ(t(4, 9), -1.625f);
  s.coverage_m[1] = 10;  // (-160, -130) / 10 clips to (-8, -8)
  hetuav::encode_observation(s, 1, t, v2);
  EXPECT_FLOAT_EQ(t(4, 8), -8.0f);
  EXPECT_FLOAT_EQ(t(4, 9), -8.0f);
  // No capacity: nobody claims.
  s.capacity = {0, 0};
  hetuav::encode_observation(s, 0, t, v2);
  for (int r = 2; r < 5; ++r) EXPECT_FLOAT_EQ(t(r, 12) + t(r, 13), 0) << r;
  // No coverage: offsets in units of D (GT 0: (-20, -20) / 400), nothing within; a velocity
  // along y.
  s.coverage_m[0] = 0;
  s.previous_velocity_mps[1] = {0, -12.5};
  hetuav::encode_observation(s, 0, t, v2);
  EXPECT_FLOAT_EQ(t(2, 8), -0.05f);
  EXPECT_FLOAT_EQ(t(2, 14), 0);
  EXPECT_FLOAT_EQ(t(1, 11), -0.5f);
  // A previous velocity per UAV or none.
  s.previous_velocity_mps = {{1, 0}};
  EXPECT_THROW(hetuav::encode_observation(s, 0, t, v2), std::invalid_argument);
}

TEST(Observation, LayoutsByName) {
  using hetuav::TokenLayout;
  EXPECT_EQ(TokenLayout::version_named("hetuav-tokens-v1"), hetuav::TokenVersion::kV1);
  EXPECT_EQ(TokenLayout::version_named("hetuav-tokens-v2"), hetuav::TokenVersion::kV2);
  EXPECT_FALSE(TokenLayout::version_named("hetuav-tokens-v3"));
  const auto v2 = TokenLayout::of(hetuav::TokenVersion::kV2, hetuav::ModelParams{});
  EXPECT_EQ(v2.name(), "hetuav-tokens-v2");
  EXPECT_EQ(v2.features(), 15);
  EXPECT_DOUBLE_EQ(v2.speed_scale_mps, hetuav::ModelParams{}.v_max_mps);
  // swarm_state turns previous moves into velocities (move = level * 5 + direction).
  const auto sc = hetuav::make_builtin_scenario("paper-4uav");
  const auto st = hetuav::swarm_state(
      sc, {sc.uavs[0].position, sc.uavs[1].position, sc.uavs[2].position, sc.uavs[3].position},
      {4 * 5 + 3, 0, 4, 1 * 5 + 2});
  EXPECT_DOUBLE_EQ(st.previous_velocity_mps[0].x(), sc.params.v_max_mps);   // top speed, +x
  EXPECT_DOUBLE_EQ(st.previous_velocity_mps[1].norm(), 0.0);                // level 0 hovers
  EXPECT_DOUBLE_EQ(st.previous_velocity_mps[2].norm(), 0.0);                // still
  EXPECT_DOUBLE_EQ(st.previous_velocity_mps[3].x(), -sc.params.v_min_mps);  // level 1, -x
  EXPECT_THROW(
      hetuav::swarm_state(
          sc, {sc.uavs[0].position, sc.uavs[1].position, sc.uavs[2].position, sc.uavs[3].position},
          {0}),
      std::invalid_argument);
}

TEST(PolicyFile, LoadsAndReproducesTheNumpyReference) {
  // The loader itself runs every embedded test vector (NumPy float64 forward pass) through the
  // Eigen engine and refuses the file when any logit is off by more than 1e-4 relative.
  const auto p = hetuav::api::load_policy(kManifest);
  EXPECT_EQ(p.name, "testpol");
  EXPECT_EQ(p.agents.size(), 4u);
  EXPECT_EQ(p.sha256, hetuav::api::sha256_hex(slurp(kDir / "testpol.safetensors")));
  EXPECT_EQ(p.config.actions, 25);
}

TEST(PolicyFile, Sha256MatchesKnownAnswers) {
  EXPECT_EQ(hetuav::api::sha256_hex(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hetuav::api::sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

// Writes a corrupted copy (weights bytes and/or manifest edited) and returns the loader's error.
std::string refusal(const std::function<void(std::string& weights, json& manifest)>& corrupt,
                    bool fix_sha = true, const fs::path& manifest = kManifest) {
  // One directory per test: ctest runs the tests of this file as parallel processes.
  const fs::path dir =
      fs::temp_directory_path() /
      ("hetuav-policy-test-" +
       std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  fs::create_directories(dir);
  std::string w = slurp(fs::path(manifest).replace_extension(".safetensors"));
  json m = json::parse(slurp(manifest));
  corrupt(w, m);
  if (fix_sha) m["sha256"] = hetuav::api::sha256_hex(w);
  spit(dir / "bad.safetensors", w);
  spit(dir / "bad.json", m.dump());
  try {
    hetuav::api::load_policy(dir / "bad.json");
  } catch (const hetuav::api::PolicyError& e) {
    return e.what();
  }
  return "accepted";
}

std::size_t header_end(const std::string& w) {
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i)
    n = (n << 8) | static_cast<unsigned char>(w[static_cast<std::size_t>(i)]);
  return 8 + n;
}

TEST(PolicyFile, RefusesTruncatedFile) {
  const auto msg = refusal([](std::string& w, json&) { w.resize(w.size() / 2); });
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  const auto tiny = refusal([](std::string& w, json&) { w.resize(5); });
  EXPECT_NE(tiny.find("truncated"), std::string::npos) << tiny;
}

TEST(PolicyFile, RefusesOversizedHeader) {
  const auto msg = refusal([](std::string& w, json&) {
    for (int i = 0; i < 8; ++i)
      w[static_cast<std::size_t>(i)] = static_cast<char>(i < 6 ? 0xff : 0);
  });
  EXPECT_NE(msg.find("oversized header"), std::string::npos) << msg;
}

TEST(PolicyFile, RefusesWrongDtype) {
  const auto msg = refusal([](std::string& w, json&) {
    const auto at = w.find("\"F32\"");
    w.replace(at, 5, "\"F16\"");
  });
  EXPECT_NE(msg.find("dtype 'F16', expected F32"), std::string::npos) << msg;
}

TEST(PolicyFile, RefusesMissingTensor) {
  const auto msg = refusal([](std::string& w, json&) {
    const auto at = w.find("agents.2.head.bias");
    ASSERT_LT(at, header_end(w));
    w.replace(at, 18, "agents.2.head.bia_");
  });
  EXPECT_NE(msg.find("missing tensor agents.2.head.bias"), std::string::npos) << msg;
}

TEST(PolicyFile, RefusesShapeMismatch) {
  const auto msg = refusal([](std::string&, json& m) { m["architecture"]["feedforward"] = 128; });
  EXPECT_NE(msg.find("has shape [256, 64], the architecture needs [128, 64]"), std::string::npos)
      << msg;
}

TEST(PolicyFile, RefusesFailingTestVector) {
  const auto msg = refusal([](std::string&, json& m) {
    m["test_vectors"][1]["logits"][3] = m["test_vectors"][1]["logits"][3].get<double>() + 0.5;
  });
  EXPECT_NE(msg.find("test vector 1 disagrees"), std::string::npos) << msg;
}

TEST(PolicyFile, RefusesChecksumMismatch) {
  const auto msg = refusal([](std::string& w, json&) { w[w.size() - 1] ^= 1; }, false);
  EXPECT_NE(msg.find("sha256 mismatch"), std::string::npos) << msg;
}

TEST(PolicyFile, LoadsACoupledPolicy) {
  const auto p = hetuav::api::load_policy(kCoupledManifest);
  EXPECT_EQ(p.codebook, hetuav::kCodebookSize);
  EXPECT_EQ(p.config.actions, 25 * hetuav::kCodebookSize);
  EXPECT_EQ(hetuav::api::load_policy(kManifest).codebook, 0);
}

TEST(PolicyFile, RefusesACodebookTheServiceDoesNotHave) {
  const auto renamed = refusal(
      [](std::string&, json& m) { m["action_encoding"]["precoding_codebook"][4] = "zf/0.5"; }, true,
      kCoupledManifest);
  EXPECT_NE(renamed.find("precoding_codebook[4] is 'zf/0.5', the service's is 'zf/0.3'"),
            std::string::npos)
      << renamed;
  const auto short_list =
      refusal([](std::string&, json& m) { m["action_encoding"]["precoding_codebook"].erase(5); },
              true, kCoupledManifest);
  EXPECT_NE(short_list.find("must have the 6 entries"), std::string::npos) << short_list;
  // A movement policy's head (25 actions) with a codebook: the head does not match.
  const auto head = refusal([](std::string&, json& m) {
    m["action_encoding"]["precoding_codebook"] = {"mrt/0.0", "mrt/0.3", "mrt/0.6",
                                                  "zf/0.0",  "zf/0.3",  "zf/0.6"};
  });
  EXPECT_NE(head.find("x 6 codebook entries, but the head has 25 actions"), std::string::npos)
      << head;
}

// A v2 policy: the NumPy reference on 15-feature tokens (the loader checks its test vectors);
// a layout the service does not know, or one whose width is not the architecture's, is refused.
TEST(PolicyFile, LoadsAV2PolicyAndRefusesMismatchedLayouts) {
  const auto p = hetuav::api::load_policy(kV2Manifest);
  EXPECT_EQ(p.layout.version, hetuav::TokenVersion::kV2);
  EXPECT_EQ(p.config.features, 15);
  EXPECT_DOUBLE_EQ(p.layout.speed_scale_mps, 25.0);
  EXPECT_EQ(hetuav::api::load_policy(kManifest).layout.version, hetuav::TokenVersion::kV1);
  const auto unknown =
      refusal([](std::string&, json& m) { m["observation"]["layout"] = "hetuav-tokens-v9"; });
  EXPECT_NE(unknown.find("unknown observation layout 'hetuav-tokens-v9'"), std::string::npos)
      << unknown;
  const auto width = refusal([](std::string&, json& m) {
    m["observation"]["layout"] = "hetuav-tokens-v2";
    m["observation"].erase("features");
  });
  EXPECT_NE(width.find("layout hetuav-tokens-v2 has 15 features, the architecture 8"),
            std::string::npos)
      << width;
  const auto differ = refusal([](std::string&, json& m) { m["observation"]["features"] = 15; });
  EXPECT_NE(differ.find("observation.features differs"), std::string::npos) << differ;
  // A file without an observation section is v1 (the only layout before v2).
  EXPECT_EQ(refusal([](std::string&, json& m) { m.erase("observation"); }), "accepted");
}

// Unmasked: these tests pin the actor's own choice (the safe-action rule has its own tests).
json plan_request(const std::string& mode, int seed) {
  json j = {
      {"policy", "testpol"}, {"area_m", 400}, {"mode", mode}, {"seed", seed}, {"mask", false}};
  const double xs[4][2] = {{175, 175}, {225, 225}, {175, 225}, {225, 175}};
  for (auto& x : xs)
    j["uavs"].push_back({{"position_m", {x[0], x[1], 100}}, {"coverage_m", 50}, {"capacity", 5}});
  for (int i = 0; i < 6; ++i) j["gts"].push_back({{"position_m", {30.0 * i, 100, 0}}});
  j["eves"].push_back({{"position_m", {300, 20, 0}}});
  return j;
}

TEST(Plan, GreedyIsDeterministicSamplingRepeatsProbabilitiesSumToOne) {
  const auto reg = hetuav::api::PolicyRegistry::load_dir(kDir);
  ASSERT_NE(reg.find("testpol"), nullptr);
  auto run = [&](const std::string& mode, int seed) {
    return hetuav::api::plan(reg, hetuav::api::parse_plan_request(plan_request(mode, seed)));
  };
  const json g1 = run("greedy", 1), g2 = run("greedy", 2);
  ASSERT_EQ(g1["actions"].size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(g1["actions"][k]["action"], g2["actions"][k]["action"]);
    const auto p = g1["actions"][k]["probabilities"].get<std::vector<double>>();
    ASSERT_EQ(p.size(), 25u);
    double sum = 0;
    for (double v : p) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-5);
    const int a = g1["actions"][k]["action"];
    EXPECT_EQ(a, std::max_element(p.begin(), p.end()) - p.begin());
  }
  EXPECT_EQ(run("sample", 7)["actions"], run("sample", 7)["actions"]);
  int differ = 0;
  for (int s = 0; s < 10; ++s)
    differ += run("sample", s)["actions"] != run("sample", s + 100)["actions"];
  EXPECT_GT(differ, 0);
  EXPECT_EQ(g1["policy_sha256"], reg.find("testpol")->sha256);
}

TEST(Plan, ACoupledPolicyAnswersEachUavsPrecodingChoice) {
  const auto reg = hetuav::api::PolicyRegistry::load_dir(kCoupledManifest.parent_path());
  json j = plan_request("greedy", 1);
  j["policy"] = "cbpol";
  const json out = hetuav::api::plan(reg, hetuav::api::parse_plan_request(j));
  ASSERT_EQ(out["actions"].size(), 4u);
  for (const auto& a : out["actions"]) {
    const auto p = a["probabilities"].get<std::vector<double>>();
    ASSERT_EQ(p.size(), 150u);
    const int best = static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
    const int move = a["action"], entry = a["precoding"]["codebook_entry"];
    EXPECT_EQ(move * 6 + entry, best);
    EXPECT_LT(move, 25);
    EXPECT_EQ(a["precoding"]["name"], hetuav::codebook_entry_name(entry));
  }
  // The client's parser keeps the choice; movement policies answer none.
  const auto reply = hetuav::api::parse_plan_response(out);
  EXPECT_EQ(reply.actions[2].codebook_entry, out["actions"][2]["precoding"]["codebook_entry"]);
  const auto movement = hetuav::api::parse_plan_response(
      hetuav::api::plan(hetuav::api::PolicyRegistry::load_dir(kDir),
                        hetuav::api::parse_plan_request(plan_request("greedy", 1))));
  EXPECT_EQ(movement.actions[0].codebook_entry, -1);
}

// previous_action: a v2 policy reads it (its probabilities change), a v1 policy ignores it, and
// a move outside the policy's encoding is an error at its pointer.
TEST(Plan, PreviousActionsReachV2TokensOnly) {
  const auto v2 = hetuav::api::PolicyRegistry::load_dir(kV2Manifest.parent_path());
  const auto v1 = hetuav::api::PolicyRegistry::load_dir(kDir);
  auto run = [](const hetuav::api::PolicyRegistry& reg, json j) {
    return hetuav::api::plan(reg, hetuav::api::parse_plan_request(j));
  };
  json j = plan_request("greedy", 1);
  j["policy"] = "v2pol";
  json moved = j;
  moved["uavs"][1]["previous_action"] = 4 * 5 + 3;  // top speed, +x
  const json a = run(v2, j), b = run(v2, moved);
  EXPECT_NE(a["actions"][0]["probabilities"], b["actions"][0]["probabilities"]);
  // Hovering is what an absent previous_action means.
  json hovered = j;
  for (auto& u : hovered["uavs"]) u["previous_action"] = 4;
  EXPECT_EQ(run(v2, hovered)["actions"], a["actions"]);
  json v1_moved = plan_request("greedy", 1);
  v1_moved["uavs"][1]["previous_action"] = 23;
  EXPECT_EQ(run(v1, v1_moved)["actions"], run(v1, plan_request("greedy", 1))["actions"]);
  v1_moved["uavs"][1]["previous_action"] = 25;  // a v1 policy checks the range all the same
  EXPECT_THROW(run(v1, v1_moved), hetuav::api::ApiError);
  // A request built in code with one previous move too many is refused, not read past its end.
  auto built = hetuav::api::parse_plan_request(j);
  built.previous_actions = {4, 4, 4, 4, 4};
  EXPECT_THROW(hetuav::api::plan(v2, built), hetuav::api::ApiError);
  // The client sends what it was given.
  auto req = hetuav::api::parse_plan_request(moved);
  EXPECT_EQ(req.previous_actions, (std::vector<int>{-1, 23, -1, -1}));
  EXPECT_EQ(hetuav::api::plan_request_json(req)["uavs"][1]["previous_action"], 23);
  EXPECT_FALSE(hetuav::api::plan_request_json(req)["uavs"][0].contains("previous_action"));
  // Errors: outside the encoding (25 moves), negative, not an integer.
  moved["uavs"][1]["previous_action"] = 25;
  try {
    run(v2, moved);
    ADD_FAILURE() << "accepted move 25";
  } catch (const hetuav::api::ApiError& e) {
    EXPECT_EQ(e.code(), hetuav::api::ErrorCode::kInvalidValue);
    EXPECT_EQ(e.pointer(), "/uavs/1/previous_action");
  }
  for (const json& bad : {json(-1), json(2.5), json("east")}) {
    moved["uavs"][1]["previous_action"] = bad;
    try {
      hetuav::api::parse_plan_request(moved);
      ADD_FAILURE() << "accepted " << bad.dump();
    } catch (const hetuav::api::ApiError& e) {
      EXPECT_EQ(e.pointer(), "/uavs/1/previous_action") << bad.dump();
    }
  }
}

TEST(Plan, ErrorsCarryCodeAndPointer) {
  const auto reg = hetuav::api::PolicyRegistry::load_dir(kDir);
  json j = plan_request("greedy", 1);
  j["policy"] = "nope";
  try {
    hetuav::api::plan(reg, hetuav::api::parse_plan_request(j));
    FAIL();
  } catch (const hetuav::api::ApiError& e) {
    EXPECT_EQ(e.code(), hetuav::api::ErrorCode::kUnknownPolicy);
    EXPECT_EQ(e.status(), 404);
  }
  auto expect = [](json req, hetuav::api::ErrorCode code, const std::string& ptr) {
    try {
      hetuav::api::parse_plan_request(req);
      ADD_FAILURE() << "accepted " << ptr;
    } catch (const hetuav::api::ApiError& e) {
      EXPECT_EQ(e.code(), code) << e.what();
      EXPECT_EQ(e.pointer(), ptr) << e.what();
    }
  };
  j = plan_request("greedy", 1);
  j["mode"] = "random";
  expect(j, hetuav::api::ErrorCode::kInvalidValue, "/mode");
  j = plan_request("greedy", 1);
  j["uavs"][2]["position_m"][0] = 401;
  expect(j, hetuav::api::ErrorCode::kOutOfRange, "/uavs/2/position_m/0");
  j = plan_request("greedy", 1);
  j.erase("policy");
  expect(j, hetuav::api::ErrorCode::kMissingField, "/policy");
  j = plan_request("greedy", 1);
  j["gts"][0]["pos"] = 1;
  expect(j, hetuav::api::ErrorCode::kUnknownField, "/gts/0/pos");
  // Four separate actors, three UAVs: refused, not silently remapped.
  j = plan_request("greedy", 1);
  j["uavs"].erase(3);
  try {
    hetuav::api::plan(reg, hetuav::api::parse_plan_request(j));
    FAIL();
  } catch (const hetuav::api::ApiError& e) {
    EXPECT_EQ(e.code(), hetuav::api::ErrorCode::kInvalidValue);
    EXPECT_EQ(e.pointer(), "/uavs");
  }
}

}  // namespace

namespace {

// Every policy shipped in policies/ loads (its test vectors match the Eigen engine), names a
// built-in scenario, and has one agent assignment per UAV of that scenario.
TEST(ShippedPolicies, EveryManifestLoadsForItsScenario) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(HETUAV_SHIPPED_POLICY_DIR)) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const auto p = hetuav::api::load_policy(entry.path());
    EXPECT_EQ(p.name, entry.path().stem().string());
    const hetuav::Scenario sc = hetuav::make_builtin_scenario(p.scenario, 30);
    EXPECT_EQ(p.uav_agent.size(), sc.uavs.size());
    for (int a : p.uav_agent) {
      EXPECT_GE(a, 0);
      EXPECT_LT(a, static_cast<int>(p.agents.size()));
    }
    ++count;
  }
  EXPECT_GE(count, 5);
}

}  // namespace

// DAgger's pieces on a toy teacher: safe choice, labelling at the visited states, the mixture's
// rollouts, aggregation and its file round trip, the masked cross-entropy by hand, and a small
// learning check that fails if labels, masks or the loss are wrong.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "hetuav/api/policy_file.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/policy/actions.hpp"
#include "hetuav/policy/safe_actions.hpp"
#include "hetuav/train/config.hpp"
#include "hetuav/train/dagger.hpp"
#include "hetuav/train/pipeline.hpp"

namespace fs = std::filesystem;
using namespace hetuav;
using namespace hetuav::train;

namespace {

constexpr double kLossTol = 1e-5;  // float32 arithmetic on O(1) numbers

Scenario paper() { return api::resolve_scenario("paper-4uav", fs::path(HETUAV_SCENARIOS_DIR)); }

int move_of(const ActionSpace& space, int level, Direction d) { return space.encode(level, d); }

// Toy teacher: every UAV flies +x at the lowest speed while that is allowed, else hovers.
Teacher east_teacher(const Scenario& sc) {
  return [sc](const std::vector<Vec2>& pos) {
    const ActionSpace space(sc.params);
    return choose_safely(
        sc, pos, {},
        [&](std::size_t, const std::vector<Vec2>&, const std::vector<int>&,
            const std::vector<char>& mask) {
          const int east = move_of(space, 1, Direction::kPlusX);
          return mask[static_cast<std::size_t>(east)] ? east : move_of(space, 0, Direction::kStill);
        });
  };
}

Chooser hover_student(const Scenario& sc) {
  const ActionSpace space(sc.params);
  const int still = space.encode(0, Direction::kStill);
  return [still](std::size_t, const std::vector<Vec2>&, const std::vector<int>&,
                 const std::vector<char>&) { return still; };
}

std::vector<ImitationSet> sets_for(const Scenario& sc) {
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  return std::vector<ImitationSet>(sc.uavs.size(), ImitationSet(n, ActionSpace(sc.params).size()));
}

std::vector<Vec2> starts(const Scenario& sc) {
  std::vector<Vec2> p;
  for (const auto& u : sc.uavs) p.push_back(u.position);
  return p;
}

// The self token's position (features 4, 5 of row 0) of state i, in metres.
Vec2 self_position(const Scenario& sc, const ImitationSet& d, int i) {
  const float* row = d.x.data() + static_cast<std::size_t>(i) * d.tokens * kTokenFeatures;
  return Vec2(row[4], row[5]) * sc.params.area_m;
}

// The agreement study on UAV 1's labelled states (the first `train` for training, 1 epoch): its
// table rows.
int study_rows(const nlohmann::json& file, const fs::path& out, int train, std::ostream& log) {
  agreement_study(load_config(file), out / "dagger" / "data.pt", 1, train, 1, {}, log);
  std::ifstream study(out / "agreement" / "uav1-1epochs.md");
  int rows = 0;
  for (std::string l; std::getline(study, l);)
    rows += l.rfind("| v", 0) == 0 || l.rfind("| offsets", 0) == 0;
  return rows;
}

}  // namespace

TEST(Dagger, ChooseSafelyRefusesAMoveOutsideTheMask) {
  const Scenario sc = paper();
  const ActionSpace space(sc.params);
  std::vector<Vec2> pos = starts(sc);
  pos[0] = Vec2(sc.params.area_m, 100.0);  // on the east border: +x leaves the area
  const int east = move_of(space, 1, Direction::kPlusX);
  EXPECT_THROW(choose_safely(sc, pos, {},
                             [&](std::size_t, const std::vector<Vec2>&, const std::vector<int>&,
                                 const std::vector<char>&) { return east; }),
               std::logic_error);
  const auto moves = east_teacher(sc)(pos);
  EXPECT_EQ(moves[0], move_of(space, 0, Direction::kStill));
  for (std::size_t k = 1; k < moves.size(); ++k) EXPECT_EQ(moves[k], east) << k;
}

TEST(Dagger, LabelsAreTheTeachersMovesAndTheSafeChoicesAtTheVisitedStates) {
  const Scenario sc = paper();
  const ActionSpace space(sc.params);
  const SafeActions safe(sc.params.area_m, sc.params.collision_m, space.speed_levels(),
                         sc.params.slot_s);
  const int east = move_of(space, 1, Direction::kPlusX);
  RolloutOptions o;
  o.slots = 12;
  // beta 0 with a hovering student: every visited state is the start.
  auto hovered = sets_for(sc);
  EXPECT_EQ(rollout_and_label(sc, east_teacher(sc), hover_student(sc), o, hovered), 12);
  // beta 1: the states follow the teacher, 4 m east per slot.
  o.beta = 1.0;
  auto taught = sets_for(sc);
  rollout_and_label(sc, east_teacher(sc), hover_student(sc), o, taught);
  const double step = space.speed_levels()[1] * sc.params.slot_s;
  for (std::size_t k = 0; k < sc.uavs.size(); ++k) {
    ASSERT_EQ(hovered[k].size(), 12);
    ASSERT_EQ(taught[k].size(), 12);
    std::vector<char> mask;
    std::vector<Vec2> next = starts(sc);
    for (std::size_t j = 0; j < k; ++j) next[j] = safe.target(next[j], east);
    safe.choices(next, k, mask);
    for (int i = 0; i < 12; ++i) {
      EXPECT_EQ(hovered[k].y[static_cast<std::size_t>(i)], east);
      EXPECT_NEAR((self_position(sc, hovered[k], i) - sc.uavs[k].position).norm(), 0.0, 1e-3);
      EXPECT_NEAR((self_position(sc, taught[k], i) - sc.uavs[k].position).x(), step * i, 1e-3)
          << k << " " << i;
      for (int m = 0; m < space.size(); ++m)
        EXPECT_EQ(hovered[k].mask[static_cast<std::size_t>(i * space.size() + m)],
                  mask[static_cast<std::size_t>(m)]);
    }
  }
  // Aggregation keeps both and survives the checkpoint file.
  ImitationSet all = hovered[1];
  all.append(taught[1]);
  EXPECT_EQ(all.size(), 24);
  torch::serialize::OutputArchive out;
  all.save(out);
  const fs::path f =
      fs::temp_directory_path() / ("hetuav_dagger_set_" + std::to_string(::getpid()) + ".pt");
  out.save_to(f.string());
  torch::serialize::InputArchive in;
  in.load_from(f.string());
  ImitationSet back;
  back.load(in);
  fs::remove(f);
  EXPECT_EQ(back.size(), 24);
  EXPECT_EQ(back.x, all.x);
  EXPECT_EQ(back.y, all.y);
  EXPECT_EQ(back.mask, all.mask);
  ImitationSet other(3, 25);
  EXPECT_THROW(all.append(other), std::invalid_argument);
}

TEST(Dagger, ATeacherMoveOutsideTheSafeChoicesIsRefused) {
  const Scenario sc = paper();
  const ActionSpace space(sc.params);
  std::vector<Vec2> pos = starts(sc);
  pos[2] = Vec2(0.0, 50.0);  // on the west border
  std::vector<int> moves(sc.uavs.size(), space.encode(0, Direction::kStill));
  moves[2] = space.encode(2, Direction::kMinusX);
  auto data = sets_for(sc);
  EXPECT_THROW(label_state(sc, pos, {}, moves, data), std::invalid_argument);
  for (const auto& d : data) EXPECT_EQ(d.size(), 0);  // nothing added: the sets stay aligned
}

TEST(Dagger, JitteredStartsStayInTheAreaAndApart) {
  const Scenario sc = paper();
  EXPECT_EQ(jittered_starts(sc, 0.0, 1), starts(sc));
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const auto p = jittered_starts(sc, 40.0, seed);
    for (std::size_t k = 0; k < p.size(); ++k) {
      EXPECT_LE((p[k] - sc.uavs[k].position).norm(), 40.0 + 1e-9);
      EXPECT_GE(p[k].minCoeff(), 0.0);
      EXPECT_LE(p[k].maxCoeff(), sc.params.area_m);
      for (std::size_t j = k + 1; j < p.size(); ++j)
        EXPECT_GE((p[k] - p[j]).norm(), sc.params.collision_m);
    }
  }
}

TEST(Dagger, MaskedCrossEntropyByHand) {
  const auto logits = torch::tensor({{1.0f, 2.0f, 3.0f}, {0.5f, -1.0f, 4.0f}});
  const auto labels = torch::tensor({std::int64_t{0}, std::int64_t{1}});
  const auto allowed = torch::tensor({{true, false, true}, {false, true, false}});
  // Row 0: softmax over {1, 3}; row 1: one allowed move, probability 1.
  const double row0 = -std::log(std::exp(1.0) / (std::exp(1.0) + std::exp(3.0)));
  EXPECT_NEAR(masked_cross_entropy(logits, labels, allowed).item<double>(), row0 / 2.0, kLossTol);
}

TEST(Dagger, ImitationLearnsAToyTeacherFromItsOwnStates) {
  // The teacher flies every UAV toward the area's centre line x = D/2 (+x left of it, -x right of
  // it, still within 30 m): a function of the self token that a small actor learns in a few
  // rounds of rollouts from jittered starts.
  torch::set_num_threads(1);
  torch::manual_seed(5);
  const Scenario sc = paper();
  const ActionSpace space(sc.params);
  const double mid = sc.params.area_m / 2.0;
  const Teacher centre = [&](const std::vector<Vec2>& pos) {
    return choose_safely(
        sc, pos, {},
        [&](std::size_t k, const std::vector<Vec2>& now, const std::vector<int>&,
            const std::vector<char>& mask) {
          const double dx = mid - now[k].x();
          const int m = std::abs(dx) < 30.0
                            ? space.encode(0, Direction::kStill)
                            : space.encode(3, dx > 0 ? Direction::kPlusX : Direction::kMinusX);
          return mask[static_cast<std::size_t>(m)] ? m : space.encode(0, Direction::kStill);
        });
  };
  ActorConfig net;
  net.d_model = 16;
  net.heads = 2;
  net.layers = 1;
  net.feedforward = 32;
  net.mlp = {64};
  net.actions = space.size();
  TokenNet actor(net);
  torch::optim::Adam opt(actor->parameters(), torch::optim::AdamOptions(3e-3));
  std::mt19937_64 rng(1);
  TokenMatrix tok;
  torch::Generator gen = at::detail::createCPUGenerator(0);
  const Chooser student = [&](std::size_t k, const std::vector<Vec2>& pos, const std::vector<int>&,
                              const std::vector<char>& mask) {
    encode_observation(swarm_state(sc, pos), static_cast<int>(k), tok);
    torch::NoGradGuard ng;
    auto logits = actor->forward(tokens_tensor(tok))[0];
    for (int m = 0; m < space.size(); ++m)
      if (!mask[static_cast<std::size_t>(m)]) logits[m] = -1e9f;
    return static_cast<int>(logits.argmax().item<std::int64_t>());
  };
  // Only UAV 0's labels train the one actor here.
  std::vector<ImitationSet> data = sets_for(sc);
  std::vector<ImitationSet> held = sets_for(sc);
  for (int round = 0; round < 5; ++round) {
    for (int e = 0; e < 6; ++e) {
      RolloutOptions o;
      o.beta = round == 0 ? 1.0 : 0.3;
      o.start_jitter_m = 150.0;
      o.slots = 20;
      o.seed = static_cast<std::uint64_t>(100 * round + e);
      rollout_and_label(sc, centre, student, o, data);
    }
    imitation_epochs(actor, opt, data[0], 12, 64, rng, 10.0);
  }
  // Held out: fresh starts, and a mixture with exploration so that no one state repeats.
  for (int e = 0; e < 10; ++e) {
    RolloutOptions o;
    o.beta = 0.5;
    o.epsilon = 0.3;
    o.start_jitter_m = 150.0;
    o.slots = 20;
    o.seed = static_cast<std::uint64_t>(9000 + e);
    rollout_and_label(sc, centre, student, o, held);
  }
  EXPECT_GE(imitation_agreement(actor, held[0]), 0.9);
}

TEST(Dagger, StageResumesAndExports) {
  // The stage on tiny networks with the heuristic teacher: two rounds, then a third resumed from
  // the checkpoint and the labelled states; the checkpoint exports as a policy that loads.
  torch::set_num_threads(1);
  const fs::path out =
      fs::temp_directory_path() / ("hetuav_dagger_stage_" + std::to_string(::getpid()));
  fs::remove_all(out);
  nlohmann::json tiny = {
      {"d_model", 16}, {"heads", 2}, {"layers", 1}, {"feedforward", 32}, {"mlp", {32}}};
  nlohmann::json file = {{"out", out.string()},
                         {"sac", {{"actor", tiny}, {"critic", tiny}}},
                         {"precoder", {{"method", "mrt"}}},
                         {"dagger",
                          {{"teacher", "heuristic"},
                           {"iterations", 2},
                           {"episodes", 1},
                           {"epochs", 1},
                           {"shared_actor", true},
                           {"select_seeds", {7}}}}};
  std::ostringstream log;
  dagger(load_config(file), log);
  file["dagger"]["iterations"] = 3;
  dagger(load_config(file), log);
  EXPECT_NE(log.str().find("resuming at round 2 with 80 labelled states"), std::string::npos)
      << log.str();
  // Another teacher for the same run is refused.
  nlohmann::json other = file;
  other["dagger"]["teacher"] = "sca";
  other["dagger"]["iterations"] = 4;
  EXPECT_THROW(dagger(load_config(other), log), std::runtime_error);
  std::ifstream csv(out / "dagger" / "dagger.csv");
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 4);  // header + 3 rounds
  // The selected round: its greedy episode's reward, kept as best.pt.
  std::ifstream best_file(out / "dagger" / "best.json");
  ASSERT_TRUE(best_file);
  const auto best = nlohmann::json::parse(best_file);
  EXPECT_GE(best.at("round").get<int>(), 0);
  EXPECT_LE(best.at("round").get<int>(), 2);
  EXPECT_TRUE(fs::exists(out / "dagger" / "best.pt"));
  const fs::path manifest =
      export_policy(load_config(file), out / "dagger" / "checkpoint.pt", "dagger-test", log);
  // The agreement study on the labelled (v2) states: fifteen rows (v1's columns, v2 without
  // each of its three groups, v2 whole; three sizes each).
  EXPECT_EQ(study_rows(file, out, 80, log), 15);
  EXPECT_THROW(agreement_study(load_config(file), out / "dagger" / "data.pt", 1, 500, 1, {}, log),
               std::invalid_argument);
  // A shared actor exports as one agent driving every UAV, in the run's layout.
  const auto policy = api::load_policy(manifest);
  EXPECT_EQ(policy.agents.size(), 1u);
  EXPECT_EQ(policy.uav_agent, std::vector<int>(4, 0));
  EXPECT_EQ(policy.layout.version, TokenVersion::kV2);
  EXPECT_EQ(policy.config.features, kTokenFeaturesV2);
  // The run's layout is fixed: resuming it with v1 tokens is refused.
  nlohmann::json v1 = file;
  v1["dagger"]["iterations"] = 4;
  v1["dagger"]["observation"] = "hetuav-tokens-v1";
  EXPECT_THROW(dagger(load_config(v1), log), std::runtime_error);
  // A fresh v1 run: a v1 policy, and the study's two v1 feature sets.
  fs::remove_all(out);
  v1["dagger"]["iterations"] = 2;
  dagger(load_config(v1), log);
  const auto p1 = api::load_policy(
      export_policy(load_config(v1), out / "dagger" / "checkpoint.pt", "dagger-v1", log));
  EXPECT_EQ(p1.layout.version, TokenVersion::kV1);
  EXPECT_EQ(p1.config.features, kTokenFeatures);
  EXPECT_EQ(study_rows(v1, out, 40, log), 6);
  fs::remove_all(out);
}

// Fine-tuning from the DAgger student (adapt --run finetune): it starts from dagger/best.pt in
// the student's layout, its first episodes train the critics only, then the actor learns.
TEST(Dagger, FinetuneStartsFromTheStudentAndWarmsTheCriticsFirst) {
  torch::set_num_threads(1);
  const fs::path out =
      fs::temp_directory_path() / ("hetuav_dagger_finetune_" + std::to_string(::getpid()));
  fs::remove_all(out);
  nlohmann::json tiny = {
      {"d_model", 16}, {"heads", 2}, {"layers", 1}, {"feedforward", 32}, {"mlp", {32}}};
  nlohmann::json file = {{"out", out.string()},
                         {"precoder", {{"method", "mrt"}}},
                         {"dagger",
                          {{"teacher", "heuristic"},
                           {"iterations", 1},
                           {"episodes", 1},
                           {"epochs", 1},
                           {"select_seeds", {7}}}},
                         {"adapt", {{"episodes", 1}, {"batch", 16}, {"critic_warmup_episodes", 1}}},
                         {"sac", {{"actor", tiny}, {"critic", tiny}}}};
  std::ostringstream log;
  EXPECT_THROW(adapt(load_config(file), "finetune", log), std::runtime_error);  // no student yet
  dagger(load_config(file), log);  // its team holds the default temperature, 0.3
  file["sac"]["alpha_init"] = 0.02;
  adapt(load_config(file), "finetune", log);
  EXPECT_NE(log.str().find("from " + (out / "dagger" / "best.pt").string() + " (hetuav-tokens-v2)"),
            std::string::npos)
      << log.str();
  auto actor0 = [&](const std::string& checkpoint) {
    const auto m = export_policy(load_config(file), out / checkpoint, "ft", log);
    return api::load_policy(m).agents[0]->embed_w;
  };
  const MatF student = actor0("dagger/best.pt");
  EXPECT_EQ(actor0("finetune/checkpoint.pt"), student) << "the warm-up changed the actor";
  file["adapt"]["episodes"] = 2;  // resumes; the second episode trains the actor too
  adapt(load_config(file), "finetune", log);
  EXPECT_NE(actor0("finetune/checkpoint.pt"), student);
  std::ifstream csv(out / "finetune" / "adapt.csv");
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 3);  // header + 2 episodes
  // The run's own temperature (alpha column), not the DAgger team's default 0.3.
  std::ifstream again(out / "finetune" / "adapt.csv");
  std::string header, first;
  std::getline(again, header);
  std::getline(again, first);
  std::vector<std::string> cells;
  std::stringstream row(first);
  for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
  EXPECT_NEAR(std::stod(cells.at(7)), 0.02, 1e-9) << first;
  fs::remove_all(out);
}

TEST(Dagger, ConfigurationErrorsNameTheField) {
  auto error_of = [](const nlohmann::json& j) {
    try {
      load_config(j);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of({{"dagger", {{"teacher", "oracle"}}}}).find("dagger.teacher"),
            std::string::npos);
  EXPECT_NE(error_of({{"dagger", {{"sca", {{"iterations", 0}}}}}}).find("dagger.sca.iterations"),
            std::string::npos);
  EXPECT_NE(error_of({{"dagger", {{"beta", 1.5}}}}).find("dagger.beta"), std::string::npos);
  EXPECT_NE(error_of({{"teachers", {{"candidates", {{{"teacher", "sca"}, {"scaa", {}}}}}}}})
                .find("unknown key teachers.candidates[0].scaa"),
            std::string::npos);
  EXPECT_NE(error_of({{"teachers", {{"candidates", {{{"sca", {{"coverage_weight", -1}}}}}}}}})
                .find("teachers.candidates[0].sca.coverage_weight"),
            std::string::npos);
  const TrainConfig c = load_config(
      {{"teachers", {{"candidates", {{{"teacher", "sca"}, {"sca", {{"coverage_weight", 4}}}}}}}},
       {"dagger", {{"sca", {{"energy_weight_scale", 0.5}}}}}});
  ASSERT_EQ(c.teacher_candidates.size(), 1u);
  EXPECT_DOUBLE_EQ(c.teacher_candidates[0].sca.coverage_weight, 4.0);
  EXPECT_EQ(c.teacher_candidates[0].sca.iterations, 8);  // the planner's default
  EXPECT_DOUBLE_EQ(c.teacher.sca.energy_weight_scale, 0.5);
  EXPECT_EQ(load_config(to_json(c)).teacher_candidates.size(), 1u);
}

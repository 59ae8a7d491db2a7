// The heuristic expert: deterministic, claims within capacity and coverage, strongest UAV
// first, moves that close the distance to the target, no collisions, and an episode that beats
// hovering on both secrecy and energy.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "hetuav/api/scenario_json.hpp"
#include "hetuav/model/energy.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/planning/simple_policies.hpp"
#include "hetuav/precoding/baselines.hpp"

using namespace hetuav;

namespace {
Scenario paper() {
  return api::resolve_scenario("paper-4uav", std::filesystem::path(HETUAV_SCENARIOS_DIR));
}
std::vector<Vec2> starts(const Scenario& sc) {
  std::vector<Vec2> p;
  for (const auto& u : sc.uavs) p.push_back(u.position);
  return p;
}
}  // namespace

TEST(Expert, ClaimsRespectCapacityCoverageAndExclusivity) {
  const Scenario sc = paper();
  const HeuristicExpert ex(sc);
  std::set<int> seen;
  for (std::size_t k = 0; k < sc.uavs.size(); ++k) {
    EXPECT_LE(static_cast<int>(ex.claims()[k].size()), sc.uavs[k].capacity);
    for (const int i : ex.claims()[k]) {
      EXPECT_TRUE(seen.insert(i).second) << "GT " << i << " claimed twice";
      EXPECT_LE((sc.gts[static_cast<std::size_t>(i)].position - ex.targets()[k]).norm(),
                sc.uavs[k].coverage_m + 1e-9);
    }
    for (std::size_t j = 0; j < k; ++j)
      EXPECT_GE((ex.targets()[k] - ex.targets()[j]).norm(), 2 * sc.params.collision_m - 1e-9);
  }
  // The strongest UAV (capacity 7, coverage 75 m) fills its capacity.
  EXPECT_EQ(static_cast<int>(ex.claims()[1].size()), sc.uavs[1].capacity);
}

TEST(Expert, DeterministicAndClosesTheDistance) {
  const Scenario sc = paper();
  const HeuristicExpert ex(sc);
  const ActionSpace space(sc.params);
  auto pos = starts(sc);
  EXPECT_EQ(ex.act(pos), HeuristicExpert(sc).act(pos));
  // Far from the target (beyond the slack plus a full step), every move gets closer.
  for (int t = 0; t < 5; ++t) {
    const auto acts = ex.act(pos);
    for (std::size_t k = 0; k < pos.size(); ++k) {
      const Action a = space.decode(acts[k]);
      const Vec2 next = pos[k] + a.speed_mps * sc.params.slot_s * direction_vector(a.direction);
      const double before = (pos[k] - ex.targets()[k]).norm();
      if (before > 0.25 * sc.uavs[k].coverage_m + sc.params.v_max_mps * sc.params.slot_s) {
        EXPECT_LT((next - ex.targets()[k]).norm(), before) << "UAV " << k << " slot " << t;
      }
      pos[k] = next;
    }
  }
}

TEST(Expert, NeverCausesACollision) {
  // Four UAVs packed around one point: the expert's moves must keep every pair >= d_c apart.
  Scenario sc = paper();
  const Vec2 c(200, 200);
  std::vector<Vec2> pos = {c + Vec2(0, 0), c + Vec2(6, 0), c + Vec2(0, 6), c + Vec2(6, 6)};
  const HeuristicExpert ex(sc);
  const ActionSpace space(sc.params);
  for (int t = 0; t < 20; ++t) {
    std::vector<Action> acts;
    for (const int a : ex.act(pos)) acts.push_back(space.decode(a));
    const MoveResult m = apply_moves(sc.params, pos, acts);
    for (std::size_t k = 0; k < pos.size(); ++k) EXPECT_FALSE(m.collision[k]) << "slot " << t;
    pos = m.positions;
  }
}

TEST(Expert, EpisodeBeatsHoveringOnSecrecyAndEnergy) {
  const Scenario sc = paper();
  const HeuristicExpert ex(sc);
  auto play = [&](bool expert) {
    Environment env(sc, std::shared_ptr<Precoder>(make_precoder("mrt", {})));
    env.reset(30);
    while (!env.done())
      env.step(expert ? ex.act(env.state().uav_positions)
                      : hover_actions(env.action_space(), static_cast<int>(sc.uavs.size())));
    return env.totals();
  };
  const auto e = play(true), h = play(false);
  EXPECT_GT(e.cumulative_secrecy, h.cumulative_secrecy);
  EXPECT_LT(e.energy_j, h.energy_j);
  EXPECT_EQ(e.collisions, 0);
  EXPECT_EQ(e.out_of_area, 0);
}

TEST(Expert, OptionsAreValidated) {
  HeuristicExpertOptions o;
  o.energy_weight = -1;
  EXPECT_THROW(HeuristicExpert(paper(), o), std::invalid_argument);
}

// The SCA trajectory planner (SCA-S2DC's trajectory half): monotone surrogate, every iterate
// inside the speed disc, the area and the collision separation, discrete moves that keep the
// separation, and an episode that beats hovering.
#include <gtest/gtest.h>

#include <filesystem>

#include "hetuav/api/scenario_json.hpp"
#include "hetuav/model/random.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/sca_planner.hpp"
#include "hetuav/planning/simple_policies.hpp"
#include "hetuav/precoding/baselines.hpp"

using namespace hetuav;

namespace {

constexpr double kGeomTol = 1e-6;        // m: Ipopt's constraint tolerance on metre scales
constexpr double kMonotoneSlack = 1e-9;  // relative

Scenario paper() {
  return api::resolve_scenario("paper-4uav", std::filesystem::path(HETUAV_SCENARIOS_DIR));
}

void expect_feasible(const Scenario& sc, const std::vector<Vec2>& from, const ScaPlan& plan,
                     const std::string& what) {
  const auto& P = sc.params;
  ASSERT_EQ(plan.continuous.size(), from.size());
  for (std::size_t k = 0; k < from.size(); ++k) {
    const Vec2 q = plan.continuous[k];
    EXPECT_LE((q - from[k]).norm(), P.v_max_mps * P.slot_s + kGeomTol) << what << " uav " << k;
    EXPECT_GE(q.minCoeff(), -kGeomTol) << what;
    EXPECT_LE(q.maxCoeff(), P.area_m + kGeomTol) << what;
    for (std::size_t j = 0; j < k; ++j)
      EXPECT_GE((q - plan.continuous[j]).norm(), P.collision_m - kGeomTol)
          << what << " uavs " << j << "," << k;
  }
  for (std::size_t l = 1; l < plan.surrogate.size(); ++l)
    EXPECT_GE(
        plan.surrogate[l],
        plan.surrogate[l - 1] - kMonotoneSlack * std::max(1.0, std::abs(plan.surrogate[l - 1])))
        << what << " step " << l;
}

}  // namespace

TEST(Sca, MonotoneAndFeasibleFromRandomStarts) {
  const Scenario sc = paper();
  const ScaPlanner planner(sc);
  Rng rng(11);
  int moved = 0;
  for (int t = 0; t < 12; ++t) {
    std::vector<Vec2> pos;
    while (pos.size() < sc.uavs.size()) {  // random, pairwise separated starts
      const Vec2 p(rng.uniform(0, sc.params.area_m), rng.uniform(0, sc.params.area_m));
      bool ok = true;
      for (const auto& o : pos) ok = ok && (p - o).norm() >= 2 * sc.params.collision_m;
      if (ok) pos.push_back(p);
    }
    const ScaPlan plan = planner.plan(pos);
    expect_feasible(sc, pos, plan, "start " + std::to_string(t));
    EXPECT_EQ(plan.solver_failures, 0);
    if (plan.surrogate.back() > plan.surrogate.front() + 1e-6) ++moved;
    // Its GT sets follow the capacities and never share a GT.
    std::vector<int> owner(sc.gts.size(), -1);
    for (std::size_t k = 0; k < plan.gts.size(); ++k) {
      EXPECT_LE(static_cast<int>(plan.gts[k].size()), sc.uavs[k].capacity);
      for (const int i : plan.gts[k]) {
        EXPECT_EQ(owner[static_cast<std::size_t>(i)], -1);
        owner[static_cast<std::size_t>(i)] = static_cast<int>(k);
      }
    }
  }
  EXPECT_GE(moved, 10) << "SCA should improve the surrogate from almost every start";
}

TEST(Sca, PackedSwarmKeepsItsSeparation) {
  Scenario sc = paper();
  const double d = sc.params.collision_m;
  std::vector<Vec2> pos;
  for (std::size_t k = 0; k < sc.uavs.size(); ++k)  // a row at exactly d_c + 0.5 m spacing
    pos.emplace_back(200.0 + static_cast<double>(k) * (d + 0.5), 200.0);
  const ScaPlanner planner(sc);
  const ScaPlan plan = planner.plan(pos);
  expect_feasible(sc, pos, plan, "packed");
  const auto moved = apply_moves(sc.params, pos, [&] {
    std::vector<Action> a;
    const ActionSpace space(sc.params);
    for (const int i : plan.actions) a.push_back(space.decode(i));
    return a;
  }());
  for (const bool c : moved.collision) EXPECT_FALSE(c);
}

TEST(Sca, EpisodeBeatsHovering) {
  const Scenario sc = paper();
  const ScaPlanner planner(sc);
  auto play = [&](bool sca) {
    Environment env(sc, std::shared_ptr<Precoder>(make_precoder("mrt", {})));
    env.reset(30);
    while (!env.done())
      env.step(sca ? planner.act(env.state().uav_positions)
                   : hover_actions(env.action_space(), static_cast<int>(sc.uavs.size())));
    return env.totals();
  };
  const auto s = play(true), h = play(false);
  EXPECT_GT(s.cumulative_secrecy, h.cumulative_secrecy);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_EQ(s.out_of_area, 0);
}

TEST(Sca, OptionsAreValidated) {
  const Scenario sc = paper();
  ScaPlannerOptions o;
  o.iterations = 0;
  EXPECT_THROW(ScaPlanner(sc, o), std::invalid_argument);
  o = {};
  o.curvature_initial = 0.0;
  EXPECT_THROW(ScaPlanner(sc, o), std::invalid_argument);
  o = {};
  o.coverage_weight = -1.0;
  EXPECT_THROW(ScaPlanner(sc, o), std::invalid_argument);
  EXPECT_THROW(ScaPlanner(sc).plan({Vec2::Zero()}), std::invalid_argument);
}

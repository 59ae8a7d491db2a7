// The episode environment (docs/model.md section 10).
#include <gtest/gtest.h>

#include "hetuav/model/energy.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/simple_policies.hpp"

namespace {

using hetuav::Direction;

hetuav::Scenario two_uavs(hetuav::Vec2 a, hetuav::Vec2 b) {
  hetuav::Scenario s;
  s.name = "test";
  s.params.area_m = 400;
  s.params.slots = 3;
  s.uavs = {{a, 50, 2, {}}, {b, 50, 2, {}}};
  s.gts = {{{100, 100}}, {{300, 300}}};
  s.eves = {{{200, 200}}};
  return s;
}

std::shared_ptr<hetuav::Precoder> mrt() { return std::make_shared<hetuav::MrtPrecoder>(); }

TEST(Actions, EncodingAndSpeedLevels) {
  hetuav::ModelParams p;
  hetuav::ActionSpace a(p);
  ASSERT_EQ(a.size(), 25);
  const std::vector<double> expected{0.0, 4.0, 4.0 * std::pow(25.0 / 4.0, 1.0 / 3),
                                     4.0 * std::pow(25.0 / 4.0, 2.0 / 3), 25.0};
  ASSERT_EQ(a.speed_levels().size(), 5u);
  for (int l = 0; l < 5; ++l) EXPECT_NEAR(a.speed_levels()[l], expected[l], 1e-12);
  EXPECT_NEAR(a.speed_levels()[2], 7.37, 0.005);
  EXPECT_NEAR(a.speed_levels()[3], 13.57, 0.005);
  const auto act = a.decode(2 * 5 + 3);  // speed level 2, +x
  EXPECT_EQ(act.speed_level, 2);
  EXPECT_EQ(act.direction, Direction::kPlusX);
  EXPECT_EQ(hetuav::direction_name(act.direction), "+x");
  EXPECT_EQ(a.encode(2, Direction::kPlusX), 13);
  EXPECT_EQ(a.decode(4 * 5 + 4).speed_mps, 0.0);  // "still" hovers at any speed level
  EXPECT_THROW(a.decode(25), std::out_of_range);
  EXPECT_THROW(a.decode(-1), std::out_of_range);
}

TEST(Environment, CollisionRevertsBothMovesAndFlagsBoth) {
  // 10 m apart on the x axis; both fly 4 m towards each other -> 2 m apart < d_c = 5 m.
  hetuav::Environment env(two_uavs({100, 100}, {110, 100}), mrt());
  env.reset(1);
  const auto& space = env.action_space();
  const auto r =
      env.step({space.encode(1, Direction::kPlusX), space.encode(1, Direction::kMinusX)});
  EXPECT_TRUE(r.collision[0]);
  EXPECT_TRUE(r.collision[1]);
  EXPECT_EQ(r.positions[0], hetuav::Vec2(100, 100));
  EXPECT_EQ(r.positions[1], hetuav::Vec2(110, 100));
  const double hover = hetuav::propulsion_power(env.scenario().params.propulsion, 0.0);
  const double move4 = hetuav::propulsion_power(env.scenario().params.propulsion, 4.0);
  EXPECT_NEAR(r.energy_j[0], move4, 1e-12);  // the commanded speed is charged
  // The collision penalty p_col = 1 is in the reward of both.
  const double base = env.scenario().w_sr() * r.r_sr + env.scenario().w_ec() * r.r_ec;
  EXPECT_NEAR(r.rewards[0], base - 1.0, 1e-12);
  EXPECT_NEAR(r.rewards[1], base - 1.0, 1e-12);
  EXPECT_EQ(env.totals().collisions, 2);
  (void)hover;
}

TEST(Environment, MoveAwayIsNotACollision) {
  hetuav::Environment env(two_uavs({100, 100}, {110, 100}), mrt());
  env.reset(1);
  const auto& space = env.action_space();
  const auto r =
      env.step({space.encode(1, Direction::kMinusX), space.encode(1, Direction::kPlusX)});
  EXPECT_FALSE(r.collision[0]);
  EXPECT_EQ(r.positions[0], hetuav::Vec2(96, 100));
  EXPECT_EQ(r.positions[1], hetuav::Vec2(114, 100));
}

TEST(Environment, ChainedRevertsLeaveNoClosePair) {
  hetuav::ModelParams p;
  hetuav::ActionSpace space(p);
  // A at 0, B at 10, C at 17 on a line. B flies -x by 7.37 (to 2.63: collides with A who stays);
  // B is reverted; C flies -x 13.57 to 3.43: collides with A. No pair may end closer than 5 m.
  std::vector<hetuav::Vec2> pos{{50, 50}, {60, 50}, {67, 50}};
  std::vector<hetuav::Action> acts{space.decode(space.encode(0, Direction::kStill)),
                                   space.decode(space.encode(2, Direction::kMinusX)),
                                   space.decode(space.encode(3, Direction::kMinusX))};
  const auto m = hetuav::apply_moves(p, pos, acts);
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) EXPECT_GE((m.positions[a] - m.positions[b]).norm(), 5.0);
  EXPECT_TRUE(m.collision[0]);
  EXPECT_TRUE(m.collision[1]);
  EXPECT_TRUE(m.collision[2]);
}

TEST(Environment, LeavingTheAreaClipsAndFlags) {
  hetuav::Environment env(two_uavs({390, 100}, {100, 2}), mrt());
  env.reset(1);
  const auto& space = env.action_space();
  const auto r =
      env.step({space.encode(4, Direction::kPlusX), space.encode(1, Direction::kMinusY)});
  EXPECT_TRUE(r.out_of_area[0]);
  EXPECT_TRUE(r.out_of_area[1]);
  EXPECT_EQ(r.positions[0], hetuav::Vec2(400, 100));
  EXPECT_EQ(r.positions[1], hetuav::Vec2(100, 0));
  const double base = env.scenario().w_sr() * r.r_sr + env.scenario().w_ec() * r.r_ec;
  EXPECT_NEAR(r.rewards[0], base - 1.0, 1e-12);
  EXPECT_EQ(env.totals().out_of_area, 2);
}

TEST(Environment, HoverCostsHoverPowerTimesDt) {
  auto sc = two_uavs({100, 100}, {300, 300});
  sc.params.slot_s = 2.0;
  hetuav::Environment env(sc, mrt());
  env.reset(1);
  const auto r = env.step(hetuav::hover_actions(env.action_space(), 2));
  const double p0 = hetuav::propulsion_power(sc.params.propulsion, 0.0);
  EXPECT_NEAR(r.energy_j[0], p0 * 2.0, 1e-9);
  EXPECT_NEAR(r.energy_j[0], 168.49 * 2.0, 0.02);
  EXPECT_NEAR(r.r_ec, -2 * p0 * 2.0, 1e-9);
  EXPECT_FALSE(r.collision[0] || r.out_of_area[0]);
  // Default weights: w_sr = 1/N_I, w_ec = 1/(N_K P(0) dt) -> hovering swarm has r_ec term -1.
  EXPECT_NEAR(env.scenario().w_ec() * r.r_ec, -1.0, 1e-12);
  EXPECT_NEAR(r.rewards[0], r.r_sr / 2.0 - 1.0, 1e-12);
}

TEST(Environment, EpisodeEndsAfterNtSlots) {
  hetuav::Environment env(two_uavs({100, 100}, {300, 300}), mrt());
  EXPECT_THROW(env.step({0, 0}), std::logic_error);  // before reset
  env.reset(5);
  for (int t = 0; t < 3; ++t) {
    const auto r = env.step(hetuav::random_actions(env.action_space(), 2, 5, t));
    EXPECT_EQ(r.slot, t);
    EXPECT_EQ(r.done, t == 2);
  }
  EXPECT_TRUE(env.done());
  EXPECT_THROW(env.step({0, 0}), std::logic_error);
  env.reset(5);
  EXPECT_FALSE(env.done());
  EXPECT_THROW(env.step({0}), std::invalid_argument);
  EXPECT_THROW(env.step({0, 25}), std::invalid_argument);
}

TEST(Environment, SameSeedSameEpisode) {
  auto run = [](std::uint64_t seed) {
    hetuav::Environment env(hetuav::make_builtin_scenario("paper-4uav"), mrt());
    env.reset(seed);
    std::vector<double> trace;
    while (!env.done()) {
      const auto r =
          env.step(hetuav::random_actions(env.action_space(), 4, seed, env.state().slot));
      trace.push_back(r.r_sr);
    }
    return trace;
  };
  EXPECT_EQ(run(30), run(30));
  EXPECT_NE(run(30), run(31));
}

}  // namespace

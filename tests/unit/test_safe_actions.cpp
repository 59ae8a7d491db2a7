// The safe-action rule (policy/safe_actions.hpp) and /v1/plan's mask: a masked choice never
// leaves the area and never ends within d_c of another UAV, for random swarms and for every
// shipped policy.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/policy_file.hpp"
#include "hetuav/model/random.hpp"
#include "hetuav/model/scenario.hpp"
#include "hetuav/policy/actions.hpp"
#include "hetuav/policy/safe_actions.hpp"

namespace {

using hetuav::SafeActions;
using hetuav::Vec2;
using nlohmann::json;

const std::vector<double> kSpeeds = {0.0, 4.0, 7.37, 13.57, 25.0};
constexpr double kDc = 5.0;

// Move index of (speed level, direction).
int move(int level, hetuav::Direction d) { return level * 5 + static_cast<int>(d); }

TEST(SafeActions, MovesThatLeaveTheAreaAreMasked) {
  const SafeActions safe(400.0, kDc, kSpeeds);
  std::vector<char> mask;
  const std::vector<Vec2> at_left = {Vec2(3.0, 200.0)};
  const int n = safe.admissible(at_left, 0, mask);
  EXPECT_FALSE(mask[move(1, hetuav::Direction::kMinusX)]);  // 3 - 4 < 0
  EXPECT_FALSE(mask[move(4, hetuav::Direction::kMinusX)]);
  EXPECT_TRUE(mask[move(4, hetuav::Direction::kPlusX)]);
  EXPECT_TRUE(mask[move(0, hetuav::Direction::kStill)]);
  EXPECT_EQ(n, safe.moves() - 4);  // the four -x moves with a speed
  // On the corner the target may be the border itself.
  const std::vector<Vec2> corner = {Vec2(400.0, 400.0)};
  safe.admissible(corner, 0, mask);
  EXPECT_TRUE(mask[move(2, hetuav::Direction::kMinusY)]);
  EXPECT_FALSE(mask[move(1, hetuav::Direction::kPlusY)]);
}

TEST(SafeActions, DecidedUavsCountAtTheirNextPositionsTheOthersWhereTheyAre) {
  const SafeActions safe(400.0, kDc, kSpeeds);
  std::vector<char> mask;
  // UAV 1 sits 10 m east of UAV 0: +x at 7.37 m/s would end 2.63 m from it.
  std::vector<Vec2> next = {Vec2(100.0, 100.0), Vec2(110.0, 100.0)};
  safe.admissible(next, 0, mask);
  EXPECT_FALSE(mask[move(2, hetuav::Direction::kPlusX)]);
  EXPECT_TRUE(mask[move(1, hetuav::Direction::kPlusX)]);   // ends 6 m from it
  EXPECT_FALSE(mask[move(3, hetuav::Direction::kPlusX)]);  // ends 3.57 m beyond it
  EXPECT_TRUE(mask[move(4, hetuav::Direction::kPlusX)]);   // ends 15 m beyond it
  EXPECT_TRUE(mask[move(3, hetuav::Direction::kPlusY)]);   // 16.9 m from it
  // UAV 0 decides to end at (104, 100). UAV 1 may hover (6 m from that), but not move 4 m
  // west: 2 m from UAV 0's next position (6 m from where UAV 0 is now).
  next[0] = safe.target(next[0], move(1, hetuav::Direction::kPlusX));
  safe.admissible(next, 1, mask);
  EXPECT_TRUE(mask[move(0, hetuav::Direction::kStill)]);
  EXPECT_FALSE(mask[move(1, hetuav::Direction::kMinusX)]);
}

TEST(SafeActions, MaskedSwarmsStayInsideAndApart) {
  hetuav::Rng rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    const double D = rng.uniform(100.0, 800.0);
    const int K = static_cast<int>(rng.uniform_int(2, 10));
    const SafeActions safe(D, kDc, kSpeeds);
    // A safe start: inside the area, d_c apart.
    std::vector<Vec2> next;
    while (static_cast<int>(next.size()) < K) {
      const Vec2 p(rng.uniform(0.0, D), rng.uniform(0.0, D));
      if (std::all_of(next.begin(), next.end(),
                      [&](const Vec2& q) { return (p - q).norm() >= kDc; }))
        next.push_back(p);
    }
    std::vector<char> mask;
    for (int k = 0; k < K; ++k) {
      ASSERT_GT(safe.admissible(next, static_cast<std::size_t>(k), mask), 0) << "hover is safe";
      // Any admissible move (a random one: the rule holds whatever the policy prefers).
      std::vector<int> ok;
      for (int m = 0; m < safe.moves(); ++m)
        if (mask[static_cast<std::size_t>(m)]) ok.push_back(m);
      const int m = ok[static_cast<std::size_t>(
          rng.uniform_int(0, static_cast<std::int64_t>(ok.size()) - 1))];
      next[static_cast<std::size_t>(k)] = safe.target(next[static_cast<std::size_t>(k)], m);
    }
    for (int a = 0; a < K; ++a) {
      const Vec2& p = next[static_cast<std::size_t>(a)];
      EXPECT_TRUE(p.x() >= 0.0 && p.x() <= D && p.y() >= 0.0 && p.y() <= D) << trial;
      for (int b = a + 1; b < K; ++b)
        EXPECT_GE((p - next[static_cast<std::size_t>(b)]).norm(), kDc) << trial;
    }
  }
}

TEST(SafeActions, FallbackMovesAwayFromTheNearestUav) {
  const SafeActions safe(400.0, kDc, kSpeeds);
  std::vector<char> mask;
  // Two UAVs 1 m apart: every move of UAV 0 that ends within 5 m of UAV 1 is masked; the far
  // ones are not, and the fallback (used only when none is) picks the farthest.
  const std::vector<Vec2> next = {Vec2(200.0, 200.0), Vec2(201.0, 200.0)};
  safe.admissible(next, 0, mask);
  EXPECT_FALSE(mask[move(0, hetuav::Direction::kStill)]);
  EXPECT_EQ(safe.fallback(next, 0), move(4, hetuav::Direction::kMinusX));
  // What a policy may choose: the admissible moves; the fallback alone when there are none.
  const int admissible = safe.admissible(next, 0, mask);
  EXPECT_EQ(safe.choices(next, 0, mask), safe.moves() - admissible);
  EXPECT_EQ(std::count(mask.begin(), mask.end(), 1), admissible);
  // d_c of 100 m: every move (at most 25 m) ends within d_c of the other UAV.
  const SafeActions wide(400.0, 100.0, kSpeeds);
  ASSERT_EQ(wide.admissible(next, 0, mask), 0);
  EXPECT_EQ(wide.choices(next, 0, mask), wide.moves());
  EXPECT_EQ(std::count(mask.begin(), mask.end(), 1), 1);
  EXPECT_TRUE(mask[static_cast<std::size_t>(move(4, hetuav::Direction::kMinusX))]);
}

// Every shipped policy, masked, on random states of its scenario: the next positions /v1/plan
// answers are inside the area and d_c apart, greedy and sampled.
TEST(SafeActions, EveryShippedPolicyMaskedStaysInsideAndApart) {
  const auto reg = hetuav::api::PolicyRegistry::load_dir(HETUAV_SHIPPED_POLICY_DIR);
  ASSERT_GE(reg.names().size(), 5u);
  hetuav::Rng rng(29);
  for (const auto& name : reg.names()) {
    const hetuav::api::Policy* p = reg.find(name);
    const hetuav::Scenario sc = hetuav::make_builtin_scenario(p->scenario, 30);
    const double D = sc.params.area_m;
    const SafeActions safe(D, sc.params.collision_m, p->speed_levels_mps);
    for (int trial = 0; trial < 40; ++trial) {
      std::vector<Vec2> start;
      // Near the border and near each other often: where the unmasked policies fail.
      while (start.size() < sc.uavs.size()) {
        const double edge = rng.uniform() < 0.5 ? 30.0 : D;
        const Vec2 q(rng.uniform(0.0, edge), rng.uniform(0.0, D));
        if (std::all_of(start.begin(), start.end(),
                        [&](const Vec2& o) { return (q - o).norm() >= sc.params.collision_m; }))
          start.push_back(q);
      }
      hetuav::api::PlanRequest req;
      req.policy = name;
      req.state = hetuav::swarm_state(sc, start);
      req.sample = trial % 2 == 1;
      req.seed = static_cast<std::uint64_t>(trial);
      req.collision_m = sc.params.collision_m;
      const json out = hetuav::api::plan(reg, req);
      std::vector<Vec2> next;
      for (const auto& a : out["actions"])
        next.emplace_back(a["next_position_m"][0].get<double>(),
                          a["next_position_m"][1].get<double>());
      ASSERT_EQ(next.size(), start.size());
      for (std::size_t a = 0; a < next.size(); ++a) {
        const Vec2 unclipped(next[a]);  // masked moves are never clipped: compare with the move
        const int m = out["actions"][a]["action"];
        const Vec2 t = safe.target(start[a], m);
        EXPECT_LT((t - unclipped).norm(), 1e-9) << name << " " << trial << ": clipped";
        EXPECT_TRUE(t.x() >= 0.0 && t.x() <= D && t.y() >= 0.0 && t.y() <= D) << name;
        for (std::size_t b = a + 1; b < next.size(); ++b)
          EXPECT_GE((next[a] - next[b]).norm(), sc.params.collision_m) << name << " " << trial;
      }
    }
  }
}

}  // namespace

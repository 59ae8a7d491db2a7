// Coverage and greedy association (docs/model.md section 5), checked property by property over many
// random scenarios.
#include <gtest/gtest.h>

#include "hetuav/model/association.hpp"
#include "hetuav/model/random.hpp"

namespace {

TEST(Association, CoverageUsesHorizontalDistance) {
  // A GT 40 m away horizontally is 107.7 m away in 3-D: covered by a 50 m radius regardless.
  const auto a = hetuav::coverage({{0.0, 0.0}}, {50.0}, {{{40.0, 0.0}}, {{0.0, 50.0}}, {{51, 0}}});
  EXPECT_TRUE(a[0][0]);
  EXPECT_TRUE(a[0][1]);  // on the boundary: r <= C
  EXPECT_FALSE(a[0][2]);
}

TEST(Association, RandomScenariosSatisfyEveryRule) {
  hetuav::ModelParams mp;
  for (int trial = 0; trial < 1000; ++trial) {
    hetuav::Rng rng(static_cast<std::uint64_t>(trial) + 1000);
    const int K = static_cast<int>(rng.uniform_int(1, 6));
    const int N = static_cast<int>(rng.uniform_int(0, 40));
    std::vector<hetuav::Vec2> pos;
    std::vector<double> radii;
    std::vector<int> cap;
    for (int k = 0; k < K; ++k) {
      const double x = rng.uniform(0, 400), y = rng.uniform(0, 400);
      pos.emplace_back(x, y);
      radii.push_back(rng.uniform(0, 150));
      cap.push_back(static_cast<int>(rng.uniform_int(0, 8)));
    }
    std::vector<hetuav::GroundNode> gts;
    for (int i = 0; i < N; ++i) {
      const double x = rng.uniform(0, 400), y = rng.uniform(0, 400);
      gts.push_back({{x, y}});
    }
    const auto ch =
        hetuav::generate_channels(mp, pos, gts, {}, static_cast<std::uint64_t>(trial), 0);
    const auto cov = hetuav::coverage(pos, radii, gts);
    const auto a = hetuav::greedy_association(cov, cap, ch);
    std::vector<int> count(static_cast<std::size_t>(N), 0);
    for (int k = 0; k < K; ++k) {
      ASSERT_LE(static_cast<int>(a.served[k].size()), cap[k]) << "trial " << trial;
      for (int i : a.served[k]) {
        ++count[static_cast<std::size_t>(i)];
        ASSERT_TRUE(cov[k][i]) << "served GT outside coverage, trial " << trial;
        ASSERT_EQ(a.gt_uav[i], k);
      }
    }
    for (int i = 0; i < N; ++i) {
      ASSERT_LE(count[i], 1) << "GT " << i << " has two UAVs, trial " << trial;
      if (count[i] == 1) continue;
      ASSERT_EQ(a.gt_uav[i], -1);
      for (int k = 0; k < K; ++k)
        ASSERT_FALSE(cov[k][i] && static_cast<int>(a.served[k].size()) < cap[k])
            << "unserved GT " << i << " could join UAV " << k << ", trial " << trial;
    }
    ASSERT_FALSE(hetuav::check_assignment(a.served, cov, cap).has_value());
  }
}

TEST(Association, StrongerChannelWinsTheContestedGt) {
  hetuav::ChannelSet ch;
  ch.gt = {{hetuav::CVec::Constant(1, 1.0), hetuav::CVec::Constant(1, 3.0)},
           {hetuav::CVec::Constant(1, 2.0), hetuav::CVec::Constant(1, 0.5)}};
  ch.eve = {{}, {}};
  const hetuav::Coverage cov{{true, true}, {true, true}};
  // Capacity 1 each: pairs by gain: (0,1)=9, (1,0)=4, (0,0)=1, (1,1)=0.25.
  const auto a = hetuav::greedy_association(cov, {1, 1}, ch);
  EXPECT_EQ(a.served[0], std::vector<int>{1});
  EXPECT_EQ(a.served[1], std::vector<int>{0});
}

TEST(Association, TiesGoToLowerUavThenLowerGt) {
  hetuav::ChannelSet ch;
  const auto one = hetuav::CVec::Constant(1, 1.0);
  ch.gt = {{one, one}, {one, one}};
  ch.eve = {{}, {}};
  const hetuav::Coverage cov{{true, true}, {true, true}};
  const auto a = hetuav::greedy_association(cov, {1, 1}, ch);
  EXPECT_EQ(a.served[0], std::vector<int>{0});
  EXPECT_EQ(a.served[1], std::vector<int>{1});
}

TEST(Association, CheckAssignmentNamesTheViolation) {
  const hetuav::Coverage cov{{true, false}, {true, true}};
  auto v = hetuav::check_assignment({{1}, {}}, cov, {2, 2});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->uav, 0);
  EXPECT_EQ(v->slot, 0);  // GT 1 outside UAV 0's coverage
  v = hetuav::check_assignment({{0}, {0}}, cov, {2, 2});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->uav, 1);  // GT 0 twice
  v = hetuav::check_assignment({{}, {0, 1}}, cov, {2, 1});
  ASSERT_TRUE(v);
  EXPECT_EQ(v->uav, 1);
  EXPECT_EQ(v->slot, -1);  // over capacity
  v = hetuav::check_assignment({{}, {5}}, cov, {2, 2});
  ASSERT_TRUE(v);
  EXPECT_NE(v->message.find("out of range"), std::string::npos);
  EXPECT_FALSE(hetuav::check_assignment({{0}, {1}}, cov, {1, 1}));
}

}  // namespace

// The planners' claim rule: strength order (capacity x coverage, ties by index), nearest first,
// up to capacity, never a GT twice; the scratch is reused across calls.
TEST(Association, ClaimsFollowStrengthOrderNearestFirst) {
  using hetuav::Vec2;
  const std::vector<Vec2> uavs = {{0, 0}, {100, 0}, {50, 0}};
  const std::vector<double> coverage = {10, 10, 20};
  const std::vector<int> capacity = {2, 2, 1};  // strengths 20, 20, 20: index order
  const std::vector<Vec2> gts = {{90, 0}, {5, 0}, {48, 0}, {-3, 0}, {60, 0}};
  std::vector<std::vector<int>> sets;
  hetuav::ClaimScratch scratch;
  hetuav::claim_gts(uavs, coverage, capacity, gts, sets, scratch);
  // UAV 0: GT 3 (3 m), GT 1 (5 m); UAV 1: GT 0 (10 m), GT 4 (40 m); UAV 2: GT 2 (2 m).
  EXPECT_EQ(sets[0], (std::vector<int>{3, 1}));
  EXPECT_EQ(sets[1], (std::vector<int>{0, 4}));
  EXPECT_EQ(sets[2], (std::vector<int>{2}));
  // UAV 2 strongest now (1 x 50): it takes GT 2, then UAV 0 its two, UAV 1 the rest nearest.
  const std::vector<double> wide = {10, 10, 50};
  hetuav::claim_gts(uavs, wide, capacity, gts, sets, scratch);
  EXPECT_EQ(sets[2], (std::vector<int>{2}));
  EXPECT_EQ(sets[0], (std::vector<int>{3, 1}));
  EXPECT_EQ(sets[1], (std::vector<int>{0, 4}));
  // More capacity than GTs: the strongest (UAV 2, 9 x 20) takes every GT, nearest first.
  hetuav::claim_gts(uavs, coverage, {9, 9, 9}, gts, sets, scratch);
  EXPECT_EQ(sets[2], (std::vector<int>{2, 4, 0, 1, 3}));
  EXPECT_TRUE(sets[0].empty() && sets[1].empty());
  EXPECT_THROW(hetuav::claim_gts(uavs, {10}, capacity, gts, sets, scratch), std::invalid_argument);
}

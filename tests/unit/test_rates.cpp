// The RSMA evaluator against SINRs computed by hand (docs/model.md sections 6-7).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "hetuav/model/rates.hpp"

namespace {

using hetuav::CVec;
using cd = std::complex<double>;
constexpr double kTol = 1e-12;

CVec vec(std::initializer_list<cd> v) {
  CVec out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (auto x : v) out[i++] = x;
  return out;
}

// One UAV, one GT, one Eve, M = 2, noise 1 W:
//   h = (1, i), g = (0.5, 0), p_c = (1, 0), p_1 = (1, i)/sqrt(2).
//   h^H p_c = 1 -> 1;  h^H p_1 = (1 + (-i)(i))/sqrt2 = sqrt2 -> 2   (conjugation matters)
//   g^H p_c = 0.5 -> 0.25;  g^H p_1 = 0.5/sqrt2 -> 0.125
//   gc = 1/(2+1) = 1/3, gp = 2/1 = 2, ec = 0.25/(0.125+1) = 2/9, ep = 0.125/(0.25+1) = 0.1
hetuav::PrecodingProblem single() {
  hetuav::PrecodingProblem p;
  p.antennas = 2;
  p.noise_w = 1.0;
  p.max_power_w = {2.0};
  p.served = {{0}};
  p.gt_coverage = {{true}};
  p.eve_coverage = {{true}};
  p.channels.gt = {{vec({1.0, cd(0, 1)})}};
  p.channels.eve = {{vec({0.5, 0.0})}};
  return p;
}

TEST(Rates, SingleUavHandComputedSinrs) {
  const auto prob = single();
  hetuav::Precoders pc(1);
  pc[0].common = vec({1.0, 0.0});
  pc[0].priv = {vec({1.0 / std::sqrt(2.0), cd(0, 1.0 / std::sqrt(2.0))})};
  const auto ev = hetuav::evaluate(prob, pc);
  const auto& g = ev.gts[0];
  EXPECT_NEAR(g.common_sinr, 1.0 / 3.0, kTol);
  EXPECT_NEAR(g.private_sinr, 2.0, kTol);
  ASSERT_EQ(ev.eve_links.size(), 1u);
  EXPECT_NEAR(ev.eve_links[0].common_sinr, 2.0 / 9.0, kTol);
  EXPECT_NEAR(ev.eve_links[0].private_sinr[0], 0.1, kTol);
  const double sc = std::log2(1 + 1.0 / 3) - std::log2(1 + 2.0 / 9);
  const double sp = std::log2(3.0) - std::log2(1.1);
  EXPECT_NEAR(ev.uavs[0].common_secrecy, sc, kTol);
  EXPECT_NEAR(g.private_secrecy, sp, kTol);
  EXPECT_NEAR(g.secrecy, sc + sp, kTol);
  EXPECT_NEAR(ev.objective, sc + sp, kTol);
  EXPECT_NEAR(ev.uavs[0].power_w, 2.0, kTol);
  EXPECT_TRUE(ev.power_ok());
  EXPECT_TRUE(ev.common_constraint_ok());
}

TEST(Rates, SecrecyIsClippedAndConstraintsReported) {
  auto prob = single();
  prob.channels.eve = {{vec({3.0, 0.0})}};  // a strong Eve aligned with the common beam
  hetuav::Precoders pc(1);
  pc[0].common = vec({1.0, 0.0});
  pc[0].priv = {vec({1.0, 0.0})};  // power 2 = budget
  const auto ev = hetuav::evaluate(prob, pc);
  // GT: h^H p_c = 1, h^H p_1 = 1 -> gc = 1/2; Eve: 9 and 9 -> ec = 9/10, ep = 9/10.
  EXPECT_NEAR(ev.gts[0].common_sinr, 0.5, kTol);
  EXPECT_NEAR(ev.eve_links[0].common_sinr, 0.9, kTol);
  EXPECT_EQ(ev.uavs[0].common_secrecy, 0.0);
  EXPECT_FALSE(ev.common_constraint_ok());
  EXPECT_NEAR(ev.common_violation, std::log2(1.9) - std::log2(1.5), kTol);
  // Private: gp = 1, ep = 0.9 -> Sp = 1 - log2(1.9) > 0.
  EXPECT_NEAR(ev.gts[0].private_secrecy, 1.0 - std::log2(1.9), kTol);
  pc[0].priv = {vec({2.0, 0.0})};  // power 5 > 2
  EXPECT_FALSE(hetuav::evaluate(prob, pc).power_ok());
}

// Two UAVs, M = 1, noise 1. UAV 0 serves GT 0, UAV 1 serves GT 1. GT 0 and the Eve lie in both
// coverages; GT 1 only in UAV 1's.
//   p_c0 = 1, p_00 = 1; p_c1 = 0, p_11 = sqrt2. All GT channels 1, Eve channels 0.5.
//   GT 0: Iin = Q(1,GT0) = 2  -> gc = 1/(1+2+1) = 1/4, gp = 1/(2+1) = 1/3
//   GT 1: Iin = 0 (UAV 0 does not cover it) -> gc = 0, gp = 2
//   Eve on UAV 0: Iin = Q(1,e) = 0.5 -> ec = 0.25/(0.25+0.5+1) = 1/7, ep = 0.25/(0.25+0.5+1) = 1/7
//   Eve on UAV 1: Iin = Q(0,e) = 0.5 -> ec = 0, ep = 0.5/(0.5+1) = 1/3
hetuav::PrecodingProblem pair() {
  hetuav::PrecodingProblem p;
  p.antennas = 1;
  p.noise_w = 1.0;
  p.max_power_w = {5.0, 5.0};
  p.served = {{0}, {1}};
  p.gt_coverage = {{true, false}, {true, true}};
  p.eve_coverage = {{true}, {true}};
  const CVec one = CVec::Constant(1, 1.0), half = CVec::Constant(1, 0.5);
  p.channels.gt = {{one, one}, {one, one}};
  p.channels.eve = {{half}, {half}};
  return p;
}

hetuav::Precoders pair_precoders() {
  hetuav::Precoders pc(2);
  pc[0].common = CVec::Constant(1, 1.0);
  pc[0].priv = {CVec::Constant(1, 1.0)};
  pc[1].common = CVec::Constant(1, 0.0);
  pc[1].priv = {CVec::Constant(1, std::sqrt(2.0))};
  return pc;
}

TEST(Rates, TwoUavInterferenceFromCoveringUavsOnly) {
  const auto ev = hetuav::evaluate(pair(), pair_precoders());
  EXPECT_NEAR(ev.gts[0].common_sinr, 0.25, kTol);
  EXPECT_NEAR(ev.gts[0].private_sinr, 1.0 / 3.0, kTol);
  EXPECT_NEAR(ev.gts[1].common_sinr, 0.0, kTol);
  EXPECT_NEAR(ev.gts[1].private_sinr, 2.0, kTol);
  ASSERT_EQ(ev.eve_links.size(), 2u);
  EXPECT_NEAR(ev.eve_links[0].common_sinr, 1.0 / 7.0, kTol);
  EXPECT_NEAR(ev.eve_links[0].private_sinr[0], 1.0 / 7.0, kTol);
  EXPECT_NEAR(ev.eve_links[1].common_sinr, 0.0, kTol);
  EXPECT_NEAR(ev.eve_links[1].private_sinr[0], 1.0 / 3.0, kTol);
  const double s0 =
      (std::log2(1.25) - std::log2(8.0 / 7)) + (std::log2(4.0 / 3) - std::log2(8.0 / 7));
  const double s1 = 0.0 + (std::log2(3.0) - std::log2(4.0 / 3));
  EXPECT_NEAR(ev.gts[0].secrecy, s0, kTol);
  EXPECT_NEAR(ev.gts[1].secrecy, s1, kTol);
  EXPECT_NEAR(ev.objective, std::min(s0, s1), kTol);
  EXPECT_NEAR(ev.sum_secrecy, s0 + s1, kTol);
}

TEST(Rates, CoverageDecidesWhetherInterferenceCounts) {
  auto prob = pair();
  prob.gt_coverage[0][1] = true;  // now UAV 0 covers GT 1 too: Q(0, GT1) = 2 interferes
  const auto ev = hetuav::evaluate(prob, pair_precoders());
  EXPECT_NEAR(ev.gts[1].private_sinr, 2.0 / (2.0 + 1.0), kTol);
}

TEST(Rates, ObjectiveIsMinimumOfPerGtSecrecy) {
  // Three GTs on one UAV: the common secrecy is split equally, F is the minimum S_i.
  hetuav::PrecodingProblem p;
  p.antennas = 3;
  p.noise_w = 1.0;
  p.max_power_w = {10.0};
  p.served = {{0, 1, 2}};
  p.gt_coverage = {{true, true, true}};
  p.eve_coverage = {{}};
  p.channels.gt = {{vec({1, 0, 0}), vec({0, 2, 0}), vec({0, 0, 3})}};
  p.channels.eve = {{}};
  hetuav::Precoders pc(1);
  pc[0].common = vec({1, 1, 1});
  pc[0].priv = {vec({1, 0, 0}), vec({0, 1, 0}), vec({0, 0, 1})};
  const auto ev = hetuav::evaluate(p, pc);
  double mn = 1e9;
  for (int i = 0; i < 3; ++i) {
    const double gp = std::pow(i + 1.0, 2);  // orthogonal streams: no intra-UAV interference
    EXPECT_NEAR(ev.gts[i].private_sinr, gp, kTol);
    mn = std::min(mn, ev.gts[i].secrecy);
  }
  // common: |h_i^H p_c|^2 = (i+1)^2 against own private (i+1)^2 + 1
  const double rc_min = std::log2(1 + 1.0 / 2.0);
  EXPECT_NEAR(ev.uavs[0].common_secrecy, rc_min, kTol);  // no Eve
  EXPECT_NEAR(ev.gts[0].secrecy, rc_min / 3 + std::log2(2.0), kTol);
  EXPECT_EQ(ev.objective, mn);
  EXPECT_EQ(ev.served, 3);
}

TEST(Rates, SilentUavAndUnservedGts) {
  auto prob = pair();
  prob.served = {{0}, {}};
  hetuav::Precoders pc = hetuav::zero_precoders(prob);
  pc[0].priv[0] = CVec::Constant(1, 1.0);
  pc[1].common = CVec::Constant(1, 100.0);  // ignored: UAV 1 serves nobody, so it is silent
  const auto ev = hetuav::evaluate(prob, pc);
  EXPECT_NEAR(ev.gts[0].private_sinr, 1.0, kTol);
  EXPECT_EQ(ev.gts[1].uav, -1);
  EXPECT_EQ(ev.gts[1].secrecy, 0.0);
  EXPECT_EQ(ev.served, 1);
  prob.served = {{}, {}};
  EXPECT_EQ(hetuav::evaluate(prob, hetuav::zero_precoders(prob)).objective, 0.0);
}

TEST(Rates, ShapeErrorsThrow) {
  const auto prob = single();
  hetuav::Precoders pc(1);
  pc[0].common = vec({1.0});
  pc[0].priv = {vec({1.0, 0.0})};
  EXPECT_THROW(hetuav::evaluate(prob, pc), std::invalid_argument);
  pc[0].common = vec({1.0, 0.0});
  pc[0].priv = {};
  EXPECT_THROW(hetuav::evaluate(prob, pc), std::invalid_argument);
  EXPECT_THROW(hetuav::evaluate(prob, hetuav::Precoders(2)), std::invalid_argument);
}

}  // namespace

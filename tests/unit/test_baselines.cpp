// Baseline precoders: null-steering really nulls, the direct NLP never loses to its starts,
// and every method reports through the same evaluator.
#include <gtest/gtest.h>

#include "hetuav/model/random.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/testing/random_problem.hpp"

namespace {

hetuav::PrecodingProblem two_eve_problem(int M, std::uint64_t seed) {
  hetuav::ModelParams mp;
  mp.antennas = M;
  const hetuav::Vec2 uav(200, 200);
  hetuav::Rng rng(seed);
  std::vector<hetuav::GroundNode> gts, eves;
  for (int i = 0; i < 3; ++i) {
    const double x = rng.uniform(150, 250), y = rng.uniform(150, 250);
    gts.push_back({{x, y}});
  }
  for (int e = 0; e < 2; ++e) {
    const double x = rng.uniform(120, 280), y = rng.uniform(120, 280);
    eves.push_back({{x, y}});
  }
  std::vector<hetuav::Uav> uavs{{uav, 200.0, 3, {}}};
  auto ch = hetuav::generate_channels(mp, {uav}, gts, eves, seed, 0);
  return hetuav::make_problem(mp, uavs, {uav}, gts, eves, std::move(ch), {{0, 1, 2}});
}

TEST(Zf, NullsEveryEveWhenAntennasAllow) {
  for (std::uint64_t t = 0; t < 10; ++t) {
    const auto prob = two_eve_problem(4, t);  // 2 Eves < M = 4
    const auto r = hetuav::ZfPrecoder().precode(prob, nullptr);
    ASSERT_EQ(r.evaluation.eve_links.size(), 2u);
    for (const auto& link : r.evaluation.eve_links)
      for (double sinr : link.private_sinr) EXPECT_LT(sinr, 1e-12);
    for (int i = 0; i < 3; ++i) EXPECT_GT(r.evaluation.gts[i].private_secrecy, 0.0);
    EXPECT_TRUE(r.evaluation.power_ok(1e-12));
    EXPECT_NEAR(r.evaluation.uavs[0].power_w, 35.0, 1e-9);
  }
}

TEST(Zf, FallsBackToMatchedFilterWithTooManyEves) {
  const auto prob = two_eve_problem(2, 3);  // 2 Eves = M: no null space
  const auto zf = hetuav::ZfPrecoder().precode(prob, nullptr);
  const auto mrt = hetuav::MrtPrecoder().precode(prob, nullptr);
  EXPECT_NEAR(zf.evaluation.objective, mrt.evaluation.objective, 1e-12);
}

TEST(Direct, NeverWorseThanItsStartsAndFeasible) {
  hetuav::DirectOptions o;
  o.max_iterations = 200;
  hetuav::DirectPrecoder direct(o);
  for (std::uint64_t t = 0; t < 6; ++t) {
    const auto prob = two_eve_problem(t % 2 ? 2 : 4, 40 + t);
    const auto r = direct.precode(prob, nullptr);
    for (const char* m : {"mrt", "zf"}) {
      const double f = hetuav::make_precoder(m, {})->precode(prob, nullptr).evaluation.objective;
      EXPECT_GE(r.evaluation.objective, f - 1e-9) << m << " instance " << t;
    }
    EXPECT_TRUE(r.evaluation.power_ok(1e-9));
    EXPECT_TRUE(r.evaluation.common_constraint_ok(1e-6));
  }
}

TEST(Direct, ThreadsDoNotChangeTheAnswer) {
  for (std::uint64_t t = 0; t < 4; ++t) {
    const auto prob = two_eve_problem(t % 2 ? 2 : 4, 60 + t);
    hetuav::DirectOptions o;
    o.max_iterations = 200;
    o.threads = 1;
    const auto r1 = hetuav::DirectPrecoder(o).precode(prob, nullptr);
    o.threads = 3;
    const auto r3 = hetuav::DirectPrecoder(o).precode(prob, nullptr);
    EXPECT_EQ(r1.evaluation.objective, r3.evaluation.objective) << t;
    EXPECT_EQ(r1.trace, r3.trace) << t;
    EXPECT_EQ(r1.iterations, r3.iterations) << t;
    EXPECT_EQ(r1.message, r3.message) << t;
    EXPECT_EQ(r1.precoders[0].priv, r3.precoders[0].priv) << t;
  }
}

// Population instance 27 (2 UAVs, M = 2, 5 GTs, 3 Eves) used to give 4.26 or 6.09 from one
// call to the next in one process: its starts' NLPs failed the KKT factorisation (a phase gauge
// per vector, gradient-free rows of switched-off common streams, too few negative eigenvalues
// counted in 2x2 pivots), so Ipopt went to its restoration phase through its fallback, which
// reads line-search reference values it never set (Ipopt 3.11; valgrind: "depends on
// uninitialised value(s)" in RestoFilterConvergenceCheck). Now every start solves without it.
TEST(Direct, RepeatedCallsGiveOneAnswer) {
  for (const std::uint64_t t : {27, 33}) {
    const hetuav::PrecodingProblem p = hetuav::random_precoding_problem(7000 + t);
    const double f0 = hetuav::DirectPrecoder().precode(p, nullptr).evaluation.objective;
    for (int r = 0; r < 4; ++r) {
      hetuav::DirectOptions o;
      o.threads = 1 + r % 2;
      EXPECT_EQ(hetuav::DirectPrecoder(o).precode(p, nullptr).evaluation.objective, f0)
          << "instance " << t << ", call " << r;
    }
  }
}

TEST(Direct, OptionsAreValidated) {
  for (int threads : {0, 65}) {
    hetuav::DirectOptions o;
    o.threads = threads;
    EXPECT_THROW(o.validate(), std::invalid_argument) << threads;
    EXPECT_THROW(hetuav::DirectPrecoder{o}, std::invalid_argument) << threads;
  }
  EXPECT_NO_THROW(hetuav::DirectOptions{}.validate());
}

TEST(Methods, FactoryKnowsEveryMethodAndRejectsOthers) {
  for (const char* m : {"s2dc", "mrt", "zf", "direct"})
    EXPECT_EQ(hetuav::make_precoder(m, {})->name(), m);
  EXPECT_THROW(hetuav::make_precoder("sdp", {}), std::invalid_argument);
}

}  // namespace

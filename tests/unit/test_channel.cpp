// Channel model against hand calculations (docs/model.md section 4).
#include <gtest/gtest.h>

#include <cmath>

#include "hetuav/model/channel.hpp"

namespace {

using hetuav::ChannelParams;
constexpr double kDegTol = 1e-9;
constexpr double kProbTol = 1e-6;
constexpr double kDbTol = 1e-4;
constexpr double kMeanGainRelTol = 0.02;  // the 2 %

// Hand calculations (H = 100 m, f_c = 2.4 GHz, c = 299792458 m/s, a = 9.61, b = 0.15):
//  r = 0:   d = 100,        theta = 90,        P_LoS = 1/(1+9.61 e^{-0.15*80.39})  = 0.9999443
//           FSPL = 20 log10(4 pi 2.4e9 100 / c) = 80.05201 dB, L = 80.05201 + 1*0.99994 +
//           20*0.0000557
//  r = 100: d = 141.42136,  theta = 45,        P_LoS = 1/(1+9.61 e^{-5.3085})      = 0.9545963
//           FSPL = 83.06231 dB, L = 83.06231 + 0.9545963 + 20 * 0.0454037 = 84.92498 dB
//  r = 300: d = 316.22777,  theta = 18.434949, P_LoS = 0.2810899
//           FSPL = 90.05201 dB, L = 90.05201 + 0.2810899 + 20 * 0.7189101 = 104.71130 dB
struct Geometry {
  double r, theta, plos, loss_db;
};
constexpr Geometry kGeometries[] = {
    {0.0, 90.0, 0.9999443123, 81.0530661},
    {100.0, 45.0, 0.9545963368, 84.9249776},
    {300.0, 18.4349488229, 0.2810898734, 104.7113005},
};

TEST(Channel, ElevationLosAndPathLossMatchHandCalculation) {
  ChannelParams p;
  for (const auto& g : kGeometries) {
    const double d = std::hypot(g.r, 100.0);
    EXPECT_NEAR(hetuav::elevation_deg(100.0, d), g.theta, kDegTol) << "r = " << g.r;
    EXPECT_NEAR(hetuav::los_probability(p, g.theta), g.plos, kProbTol) << "r = " << g.r;
    EXPECT_NEAR(hetuav::path_loss_db(p, 100.0, g.r), g.loss_db, kDbTol) << "r = " << g.r;
  }
}

TEST(Channel, LosProbabilityUsesDegrees) {
  // In radians the 45-degree elevation would give 1/(1+9.61 e^{-0.15(0.785-9.61)}) ~ 0.027.
  ChannelParams p;
  EXPECT_GT(hetuav::los_probability(p, 45.0), 0.9);
}

TEST(Channel, MeanGainMatchesPathLossTimesAntennas) {
  hetuav::ModelParams mp;
  for (int M : {1, 2, 4}) {
    mp.antennas = M;
    const std::vector<hetuav::Vec2> uav{{100.0, 100.0}};
    const std::vector<hetuav::GroundNode> gts{{{200.0, 100.0}}};  // r = 100 m
    double sum = 0.0;
    const int draws = 20000;
    for (int t = 0; t < draws; ++t)
      sum += hetuav::generate_channels(mp, uav, gts, {}, 7, static_cast<std::uint64_t>(t))
                 .gt[0][0]
                 .squaredNorm();
    const double expected = std::pow(10.0, -84.9249776 / 10.0) * M;
    EXPECT_NEAR(sum / draws / expected, 1.0, kMeanGainRelTol) << "M = " << M;
  }
}

TEST(Channel, SameSeedAndSlotGiveIdenticalChannels) {
  hetuav::ModelParams mp;
  const std::vector<hetuav::Vec2> uavs{{10, 20}, {300, 40}};
  const std::vector<hetuav::GroundNode> gts{{{50, 50}}, {{120, 80}}};
  const std::vector<hetuav::GroundNode> eves{{{200, 200}}};
  const auto a = hetuav::generate_channels(mp, uavs, gts, eves, 42, 3);
  const auto b = hetuav::generate_channels(mp, uavs, gts, eves, 42, 3);
  const auto c = hetuav::generate_channels(mp, uavs, gts, eves, 42, 4);
  const auto d = hetuav::generate_channels(mp, uavs, gts, eves, 43, 3);
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(a.gt[k][i], b.gt[k][i]);
      EXPECT_NE(a.gt[k][i], c.gt[k][i]);
      EXPECT_NE(a.gt[k][i], d.gt[k][i]);
    }
    EXPECT_EQ(a.eve[k][0], b.eve[k][0]);
  }
  // Adding an Eve leaves every other link unchanged (each link has its own stream).
  auto eves2 = eves;
  eves2.push_back({{10, 10}});
  const auto e = hetuav::generate_channels(mp, uavs, gts, eves2, 42, 3);
  EXPECT_EQ(a.gt[1][1], e.gt[1][1]);
  EXPECT_EQ(a.eve[0][0], e.eve[0][0]);
}

TEST(Channel, FadingIsCircularUnitVariance) {
  double re2 = 0, im2 = 0, reim = 0;
  const int n = 40000;
  for (int t = 0; t < n; ++t) {
    const auto g =
        hetuav::rayleigh_fading(1, 1, static_cast<std::uint64_t>(t), 0, hetuav::NodeKind::kGt, 0);
    re2 += g[0].real() * g[0].real();
    im2 += g[0].imag() * g[0].imag();
    reim += g[0].real() * g[0].imag();
  }
  EXPECT_NEAR(re2 / n, 0.5, 0.02);
  EXPECT_NEAR(im2 / n, 0.5, 0.02);
  EXPECT_NEAR(reim / n, 0.0, 0.02);
}

TEST(Channel, NoiseDefaultsTo1e14W) {
  ChannelParams p;
  EXPECT_NEAR(p.noise_w() / 1e-14, 1.0, 1e-12);
}

}  // namespace

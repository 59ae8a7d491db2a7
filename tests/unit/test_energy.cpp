// Propulsion power against an independent hand calculation (docs/model.md section 9).
#include <gtest/gtest.h>

#include <cmath>

#include "hetuav/model/energy.hpp"

namespace {

constexpr double kHoverTol = 0.01;  // W, the tolerance on P(0)
constexpr double kHandTol = 1e-6;   // W, the hand calculation is the same formula term by term

// P(v) written out by hand, term by term, with the constants of the paper / Zeng et al.
double hand_power(double v) {
  const double parasite = 0.5 * 0.3 * 1.225 * 0.05 * 0.503 * v * v * v;  // 0.5 d0 rho s A v^3
  const double blade = 79.86 * (1.0 + 3.0 * v * v / (120.0 * 120.0));    // P0 (1 + 3v^2/U^2)
  const double v0 = 4.03;
  const double inner = std::sqrt(1.0 + (v * v * v * v) / (4.0 * v0 * v0 * v0 * v0));
  const double induced = 88.63 * std::sqrt(inner - v * v / (2.0 * v0 * v0));
  return parasite + blade + induced;
}

TEST(Energy, HoverPowerIs168_49W) {
  hetuav::PropulsionParams p;
  EXPECT_NEAR(hetuav::propulsion_power(p, 0.0), 168.49, kHoverTol);
}

TEST(Energy, MatchesHandCalculation) {
  hetuav::PropulsionParams p;
  for (double v : {4.0, 10.0, 25.0}) {
    EXPECT_NEAR(hetuav::propulsion_power(p, v), hand_power(v), kHandTol) << "v = " << v;
  }
  // Spot values computed separately (Python, double precision), 0.01 W tolerance.
  EXPECT_NEAR(hetuav::propulsion_power(p, 4.0), 150.330, kHoverTol);
  EXPECT_NEAR(hetuav::propulsion_power(p, 10.0), 121.412, kHoverTol);
  EXPECT_NEAR(hetuav::propulsion_power(p, 25.0), 176.749, kHoverTol);
}

// The issue expects the minimum "near 10.2 m/s". That figure belongs to Zeng et al.'s fuselage
// drag ratio d0 = 0.6; with the paper's d0 = 0.3 (docs/model.md) the minimum moves to 12.01 m/s.
// Both are pinned against a brute-force scan of the hand formula (1 mm/s grid, in Python:
// d0 = 0.3 -> 12.012 m/s, 119.821 W; d0 = 0.6 -> 10.213 m/s, 126.007 W).
constexpr double kMinSpeedTol = 0.01;  // m/s

TEST(Energy, MinimumPowerSpeedWithPaperDrag) {
  hetuav::PropulsionParams p;  // d0 = 0.3
  const double vstar = hetuav::min_power_speed(p);
  EXPECT_NEAR(vstar, 12.012, kMinSpeedTol);
  EXPECT_NEAR(hetuav::propulsion_power(p, vstar), 119.821, kHoverTol);
}

TEST(Energy, MinimumNear10_2mpsWithZengDrag) {
  hetuav::PropulsionParams p;
  p.d0 = 0.6;
  const double vstar = hetuav::min_power_speed(p);
  EXPECT_NEAR(vstar, 10.213, kMinSpeedTol);
  EXPECT_NEAR(hetuav::propulsion_power(p, vstar), 126.007, kHoverTol);
  EXPECT_LT(hetuav::propulsion_power(p, vstar), hetuav::propulsion_power(p, 0.0));
  EXPECT_LT(hetuav::propulsion_power(p, vstar), hetuav::propulsion_power(p, 25.0));
}

TEST(Energy, SlotEnergyIsPowerTimesDt) {
  hetuav::PropulsionParams p;
  EXPECT_DOUBLE_EQ(hetuav::slot_energy(p, 7.0, 2.0), 2.0 * hetuav::propulsion_power(p, 7.0));
}

}  // namespace

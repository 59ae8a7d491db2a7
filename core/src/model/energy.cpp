#include "hetuav/model/energy.hpp"

#include <cmath>

namespace hetuav {

double propulsion_power(const PropulsionParams& p, double v) {
  const double blade = p.P0 * (1.0 + 3.0 * v * v / (p.U_tip * p.U_tip));
  const double v04 = std::pow(p.v0, 4);
  const double induced =
      p.P1 * std::sqrt(std::sqrt(1.0 + std::pow(v, 4) / (4.0 * v04)) - v * v / (2.0 * p.v0 * p.v0));
  const double parasite = 0.5 * p.d0 * p.rho * p.s * p.A * v * v * v;
  return blade + induced + parasite;
}

double slot_energy(const PropulsionParams& p, double v, double slot_s) {
  return propulsion_power(p, v) * slot_s;
}

double min_power_speed(const PropulsionParams& p, double v_hi) {
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = 0.0, b = v_hi;
  double c = b - g * (b - a), d = a + g * (b - a);
  for (int it = 0; it < 200 && b - a > 1e-9; ++it) {
    if (propulsion_power(p, c) < propulsion_power(p, d)) {
      b = d;
    } else {
      a = c;
    }
    c = b - g * (b - a);
    d = a + g * (b - a);
  }
  return 0.5 * (a + b);
}

}  // namespace hetuav

// Propulsion power and slot energy (docs/model.md section 9).
#pragma once

#include "hetuav/model/params.hpp"

namespace hetuav {

/// P(v) in watts for horizontal speed v (m/s), rotary-wing model of Zeng, Xu and Zhang (2019).
double propulsion_power(const PropulsionParams& p, double speed_mps);
/// E = P(v) * dt in joules.
double slot_energy(const PropulsionParams& p, double speed_mps, double slot_s);
/// The speed that minimises P(v) on [0, v_hi] (golden-section search; P is unimodal there).
double min_power_speed(const PropulsionParams& p, double v_hi = 40.0);

}  // namespace hetuav

// Every parameter of the system model (docs/model.md) with its default.
#pragma once

#include <optional>

namespace hetuav {

/// Rotary-wing propulsion model (docs/model.md section 9, Zeng-Xu-Zhang 2019).
struct PropulsionParams {
  double d0 = 0.3;        ///< fuselage drag ratio
  double rho = 1.225;     ///< air density, kg/m^3
  double s = 0.05;        ///< rotor solidity
  double A = 0.503;       ///< rotor disc area, m^2
  double U_tip = 120.0;   ///< rotor blade tip speed, m/s
  double P0 = 79.86;      ///< blade profile power in hover, W
  double P1 = 88.63;      ///< induced power in hover, W
  double v0 = 4.03;       ///< mean rotor induced velocity in hover, m/s
  void validate() const;  ///< throws std::invalid_argument on a non-positive value
};

/// Air-to-ground channel model (docs/model.md section 4).
struct ChannelParams {
  double carrier_hz = 2.4e9;         ///< f_c
  double los_a = 9.61;               ///< S-curve a
  double los_b = 0.15;               ///< S-curve b
  double eta_los_db = 1.0;           ///< excess loss in LoS
  double eta_nlos_db = 20.0;         ///< excess loss in NLoS
  double noise_psd_dbm_hz = -170.0;  ///< N0
  double bandwidth_hz = 1.0e6;       ///< B
  /// Total noise power sigma2 = N0 * B in watts (default 1e-14 W = -110 dBm).
  double noise_w() const;
  void validate() const;
};

/// Everything about one deployment except the entities themselves.
struct ModelParams {
  double area_m = 400.0;      ///< D: the area is [0, D]^2
  double altitude_m = 100.0;  ///< H: fixed UAV altitude
  int antennas = 2;           ///< M
  double max_power_w = 35.0;  ///< Pmax (a UAV may override it)
  ChannelParams channel;
  PropulsionParams propulsion;
  // Motion and decision process (docs/model.md section 10).
  double slot_s = 1.0;         ///< dt
  double v_min_mps = 4.0;      ///< smallest non-zero speed level
  double v_max_mps = 25.0;     ///< largest speed level
  int speed_levels = 5;        ///< |L| including 0
  double collision_m = 5.0;    ///< d_c
  int slots = 40;              ///< N_T
  std::optional<double> w_sr;  ///< secrecy weight; default 1 / N_I
  std::optional<double> w_ec;  ///< energy weight; default 1 / (N_K * P(0) * dt)
  double p_loc = 1.0;          ///< out-of-area penalty
  double p_col = 1.0;          ///< collision penalty
  void validate() const;       ///< throws std::invalid_argument naming the bad field
};

}  // namespace hetuav

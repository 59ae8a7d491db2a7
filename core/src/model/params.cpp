#include "hetuav/model/params.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hetuav {
namespace {
void require(bool ok, const char* field, const char* rule) {
  if (!ok) throw std::invalid_argument(std::string(field) + " " + rule);
}
bool positive(double v) { return std::isfinite(v) && v > 0.0; }
bool nonnegative(double v) { return std::isfinite(v) && v >= 0.0; }
}  // namespace

void PropulsionParams::validate() const {
  require(positive(d0), "propulsion.d0", "must be finite and > 0");
  require(positive(rho), "propulsion.rho", "must be finite and > 0");
  require(positive(s), "propulsion.s", "must be finite and > 0");
  require(positive(A), "propulsion.A", "must be finite and > 0");
  require(positive(U_tip), "propulsion.U_tip", "must be finite and > 0");
  require(nonnegative(P0), "propulsion.P0", "must be finite and >= 0");
  require(nonnegative(P1), "propulsion.P1", "must be finite and >= 0");
  require(positive(v0), "propulsion.v0", "must be finite and > 0");
}

double ChannelParams::noise_w() const {
  // dBm/Hz -> W/Hz, times bandwidth.
  return std::pow(10.0, (noise_psd_dbm_hz - 30.0) / 10.0) * bandwidth_hz;
}

void ChannelParams::validate() const {
  require(positive(carrier_hz), "channel.carrier_hz", "must be finite and > 0");
  require(positive(los_a), "channel.los_a", "must be finite and > 0");
  require(positive(los_b), "channel.los_b", "must be finite and > 0");
  require(std::isfinite(eta_los_db), "channel.eta_los_db", "must be finite");
  require(std::isfinite(eta_nlos_db), "channel.eta_nlos_db", "must be finite");
  require(std::isfinite(noise_psd_dbm_hz) && noise_psd_dbm_hz > -250 && noise_psd_dbm_hz < 0,
          "channel.noise_psd_dbm_hz", "must be in (-250, 0) dBm/Hz");
  require(positive(bandwidth_hz), "channel.bandwidth_hz", "must be finite and > 0");
}

void ModelParams::validate() const {
  require(positive(area_m) && area_m <= 1e6, "area_m", "must be in (0, 1e6]");
  require(positive(altitude_m) && altitude_m <= 1e4, "altitude_m", "must be in (0, 1e4]");
  require(antennas >= 1 && antennas <= 64, "antennas", "must be in 1..64");
  require(positive(max_power_w), "max_power_w", "must be finite and > 0");
  channel.validate();
  propulsion.validate();
  require(positive(slot_s), "slot_s", "must be finite and > 0");
  require(positive(v_min_mps), "v_min_mps", "must be finite and > 0");
  require(positive(v_max_mps) && v_max_mps >= v_min_mps, "v_max_mps",
          "must be finite and >= v_min_mps");
  require(speed_levels >= 2 && speed_levels <= 64, "speed_levels", "must be in 2..64");
  require(nonnegative(collision_m), "collision_m", "must be finite and >= 0");
  require(slots >= 1 && slots <= 100000, "slots", "must be in 1..100000");
  require(!w_sr || nonnegative(*w_sr), "w_sr", "must be finite and >= 0");
  require(!w_ec || nonnegative(*w_ec), "w_ec", "must be finite and >= 0");
  require(nonnegative(p_loc), "p_loc", "must be finite and >= 0");
  require(nonnegative(p_col), "p_col", "must be finite and >= 0");
}

}  // namespace hetuav

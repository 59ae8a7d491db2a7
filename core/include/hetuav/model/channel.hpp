// Air-to-ground channel model (docs/model.md section 4).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "hetuav/model/params.hpp"
#include "hetuav/model/scenario.hpp"

namespace hetuav {

using CVec = Eigen::VectorXcd;

/// Speed of light used in the free-space path loss, m/s.
constexpr double kSpeedOfLight = 299792458.0;

/// Elevation angle in degrees of a UAV at `altitude_m` seen from a ground node at 3-D distance d.
double elevation_deg(double altitude_m, double distance3d_m);
/// LoS probability (Al-Hourani S-curve) at an elevation in degrees.
double los_probability(const ChannelParams& p, double elevation_deg);
/// Mean path loss in dB at horizontal distance `horizontal_m` for a UAV at `altitude_m`.
double path_loss_db(const ChannelParams& p, double altitude_m, double horizontal_m);
/// Mean channel power gain 10^(-L/10) per antenna.
double path_gain(const ChannelParams& p, double altitude_m, double horizontal_m);

/// Channels of one slot for every UAV-node pair: gt[k][i] = h_ki, eve[k][e] = h_ke.
struct ChannelSet {
  std::vector<std::vector<CVec>> gt;
  std::vector<std::vector<CVec>> eve;
  int uavs() const { return static_cast<int>(gt.size()); }
  /// Throws std::invalid_argument unless every vector has `antennas` entries and the shapes agree.
  void validate(int antennas, int num_gts, int num_eves) const;
};

/// Kind tags that key the fading streams.
enum class NodeKind : std::uint64_t { kGt = 1, kEve = 2 };

/// Rayleigh fading of one link: g ~ CN(0, I_M), from a stream keyed by
/// (seed, slot, uav, kind, node). Every link has its own stream, so adding an entity never
/// changes the other links' channels.
CVec rayleigh_fading(int antennas, std::uint64_t seed, std::uint64_t slot, int uav, NodeKind kind,
                     int node);

/// Generates every channel of a slot from positions: h = sqrt(10^(-L/10)) * g, with every UAV
/// at params.altitude_m and every node on the ground.
ChannelSet generate_channels(const ModelParams& params, const std::vector<Vec2>& uav_positions,
                             const std::vector<GroundNode>& gts,
                             const std::vector<GroundNode>& eves, std::uint64_t seed,
                             std::uint64_t slot);
/// The same with an explicit height of each UAV above the nodes (altitudes[k] > 0).
ChannelSet generate_channels(const ModelParams& params, const std::vector<Vec2>& uav_positions,
                             const std::vector<double>& altitudes,
                             const std::vector<GroundNode>& gts,
                             const std::vector<GroundNode>& eves, std::uint64_t seed,
                             std::uint64_t slot);

}  // namespace hetuav

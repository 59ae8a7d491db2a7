// Entities, scenarios and the documented hot-spot generator (docs/model.md section 3).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "hetuav/model/params.hpp"

namespace hetuav {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

struct Uav {
  Vec2 position =
      Vec2::Zero();          ///< horizontal position (x, y); altitude is ModelParams::altitude_m
  double coverage_m = 50.0;  ///< C_k, horizontal coverage radius
  int capacity = 5;          ///< N_k, max GTs served at once
  std::optional<double> max_power_w;  ///< overrides ModelParams::max_power_w when set
};

/// A ground node (GT or Eve), on the ground (z = 0).
struct GroundNode {
  Vec2 position = Vec2::Zero();
};

/// How GTs are placed around hot spots (documented in scenarios/README.md).
struct HotspotGenerator {
  int hotspots = 4;               ///< number of hot-spot centres
  double hotspot_fraction = 0.8;  ///< share of GTs placed around hot spots; rest uniform
  double spread_m = 30.0;         ///< per-axis scale of the offset around a centre
  int tail_dof = 0;               ///< 0: Gaussian offsets; >0: Student-t offsets (fat tails)
  double centre_margin = 0.15;    ///< centres uniform in [margin*D, (1-margin)*D]^2
  void validate() const;
};

/// A named scenario instance: parameters, starting UAVs, GTs and Eves.
struct Scenario {
  std::string name;
  std::uint64_t seed = 0;  ///< seed the layout was generated from (0 for hand-made scenarios)
  ModelParams params;
  std::vector<Uav> uavs;  ///< starting positions and attributes
  std::vector<GroundNode> gts;
  std::vector<GroundNode> eves;
  /// Throws std::invalid_argument if any entity is outside [0, D]^2 or invalid.
  void validate() const;
  double uav_max_power(std::size_t k) const {
    return uavs[k].max_power_w.value_or(params.max_power_w);
  }
  double w_sr() const;  ///< resolved secrecy reward weight
  double w_ec() const;  ///< resolved energy reward weight
};

/// UAV indices by decreasing capacity x coverage radius (ties: lower index first): the order in
/// which the heuristic expert and the SCA planner let UAVs claim GTs.
std::vector<int> uavs_by_strength(const Scenario& scenario);

/// The hot-spot centres of a seed: uniform in [margin*D, (1-margin)*D]^2.
std::vector<Vec2> hotspot_centres(const HotspotGenerator& gen, double area_m, std::uint64_t seed);
/// Places `count` GTs around hot spots: GT i < round(fraction*count) is centre (i mod hotspots)
/// plus spread * (Gaussian or Student-t) offsets per axis, clipped into the area; the rest are
/// uniform. in [0, D]^2 (offsets clipped into the area).
std::vector<GroundNode> generate_hotspot_gts(const HotspotGenerator& gen, int count, double area_m,
                                             std::uint64_t seed);
/// Places `count` nodes uniformly in [0, D]^2.
std::vector<GroundNode> generate_uniform_nodes(int count, double area_m, std::uint64_t seed,
                                               std::uint64_t stream);

/// Names of the built-in scenario recipes: paper-4uav, scale-2, scale-4, ..., scale-10.
std::vector<std::string> builtin_scenario_names();
/// The default layout seed of the shipped scenario files.
constexpr std::uint64_t kDefaultScenarioSeed = 30;
/// Builds a built-in scenario for a layout seed. Throws std::invalid_argument on unknown name.
Scenario make_builtin_scenario(const std::string& name, std::uint64_t seed = kDefaultScenarioSeed);

}  // namespace hetuav

// Observation encoding (docs/model.md section 10): one set of entity tokens per UAV, used by the
// trainer and the service alike. One network therefore serves any number of UAVs, GTs and Eves.
//
// Token features (kTokenFeatures = 8), one row per entity:
//   [0..3]  entity type one-hot: self, other UAV, GT, Eve
//   [4..5]  self: own position / D; others: (u_k - u_x) / D (relative to the observing UAV)
//   [6]     coverage radius / D   (self and other UAVs; 0 for GTs and Eves)
//   [7]     capacity / 16         (self and other UAVs; 0 for GTs and Eves)
// Row order: self, other UAVs (ascending index), GTs, Eves.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "hetuav/model/scenario.hpp"

namespace hetuav {

constexpr int kTokenFeatures = 8;
constexpr double kCapacityScale = 16.0;

using TokenMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct SwarmState {
  double area_m = 400.0;
  std::vector<Vec2> uav_positions;
  std::vector<double> coverage_m;
  std::vector<int> capacity;
  std::vector<Vec2> gts;
  std::vector<Vec2> eves;
  int tokens() const { return static_cast<int>(uav_positions.size() + gts.size() + eves.size()); }
};

/// The swarm view of a scenario with the UAVs at `positions` (one per UAV of the scenario).
SwarmState swarm_state(const Scenario& scenario, const std::vector<Vec2>& positions);

/// Writes UAV k's tokens into `out` (resized to tokens() x kTokenFeatures).
void encode_observation(const SwarmState& state, int k, TokenMatrix& out);
/// The same into the first rows of `buffer`, which only ever grows (no allocation once it has
/// seen the largest swarm); returns the token count n: the tokens are buffer.topRows(n).
int encode_observation_into(const SwarmState& state, int k, TokenMatrix& buffer);

}  // namespace hetuav

// Observation encoding (docs/model.md section 10.4): one set of entity tokens per UAV, used by the
// trainer and the service alike. One network therefore serves any number of UAVs, GTs and Eves.
// Row order: self, other UAVs (ascending index), GTs, Eves. Two versioned layouts:
//
// hetuav-tokens-v1 (8 features):
//   [0..3]  entity type one-hot: self, other UAV, GT, Eve
//   [4..5]  self: own position / D; others: (u_k - u_x) / D (relative to the observing UAV k)
//   [6]     coverage radius / D   (self and other UAVs; 0 for GTs and Eves)
//   [7]     capacity / 16         (self and other UAVs; 0 for GTs and Eves)
//
// hetuav-tokens-v2 (15 features): v1's eight, then what a planner's decision is read from:
//   [8..9]   others: (u_k - u_x) / C_k, the offset in units of k's own coverage radius, clipped
//            to +-kCoverageOffsetClip (the scale at which serving is decided); self: 0
//   [10..11] self and other UAVs: the UAV's previous velocity / the action space's top speed
//            (0 before the first move, for GTs and Eves)
//   [12]     GT claimed by k, [13] GT claimed by another UAV (the claim rule of claim_gts)
//   [14]     GT or Eve within k's coverage radius
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

#include "hetuav/model/scenario.hpp"

namespace hetuav {

constexpr int kTokenFeatures = 8;  ///< hetuav-tokens-v1
constexpr int kTokenFeaturesV2 = 15;
constexpr double kCapacityScale = 16.0;
constexpr double kCoverageOffsetClip = 8.0;

using TokenMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class TokenVersion : int { kV1 = 1, kV2 = 2 };

/// How tokens are laid out: the version and, for v2, the speed its velocities are divided by.
struct TokenLayout {
  TokenVersion version = TokenVersion::kV1;
  double speed_scale_mps = 1.0;  ///< v2: the action space's top speed
  int features() const { return version == TokenVersion::kV1 ? kTokenFeatures : kTokenFeaturesV2; }
  /// "hetuav-tokens-v1" or "hetuav-tokens-v2" (the policy file's observation.layout).
  std::string_view name() const;
  /// The version a layout name stands for (nullopt for an unknown name).
  static std::optional<TokenVersion> version_named(std::string_view name);
  /// The layout of `version` for a model's action space (its top speed as the velocity scale).
  static TokenLayout of(TokenVersion version, const ModelParams& params);
  /// Throws std::invalid_argument for a non-positive or non-finite speed scale.
  void validate() const;
};

struct SwarmState {
  double area_m = 400.0;
  std::vector<Vec2> uav_positions;
  std::vector<double> coverage_m;
  std::vector<int> capacity;
  std::vector<Vec2> gts;
  std::vector<Vec2> eves;
  /// Per UAV, the velocity of its previous move (m/s); empty: every UAV hovered (an episode's
  /// first slot). Read by v2 tokens only.
  std::vector<Vec2> previous_velocity_mps;
  int tokens() const { return static_cast<int>(uav_positions.size() + gts.size() + eves.size()); }
};

/// The swarm view of a scenario with the UAVs at `positions` (one per UAV of the scenario) after
/// `previous_moves` (one action index per UAV, or empty: none yet).
SwarmState swarm_state(const Scenario& scenario, const std::vector<Vec2>& positions,
                       const std::vector<int>& previous_moves = {});

/// Writes UAV k's tokens into `out` (resized to tokens() x layout.features()).
void encode_observation(const SwarmState& state, int k, TokenMatrix& out,
                        const TokenLayout& layout = {});
/// The same into the first rows of `buffer`, which only ever grows (no allocation once it has
/// seen the largest swarm); returns the token count n: the tokens are buffer.topRows(n).
/// gt_owner (v2): who claims each GT, claim_owners(state) computed once for the whole swarm;
/// null: computed here.
int encode_observation_into(const SwarmState& state, int k, TokenMatrix& buffer,
                            const TokenLayout& layout = {},
                            const std::vector<int>* gt_owner = nullptr);
/// Who claims each GT of `state` (claim_owners of model/association.hpp): owner[i] is the UAV,
/// -1 for none. The same for every UAV's view, so a swarm decision computes it once.
void claim_owners(const SwarmState& state, std::vector<int>& owner);

}  // namespace hetuav

// Coverage and greedy association (docs/model.md sections 3 and 5).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "hetuav/model/channel.hpp"
#include "hetuav/model/scenario.hpp"

namespace hetuav {

/// Coverage A[k][x] = 1 iff the horizontal distance from UAV k to node x is <= C_k.
using Coverage = std::vector<std::vector<bool>>;

Coverage coverage(const std::vector<Vec2>& uav_positions, const std::vector<double>& coverage_m,
                  const std::vector<GroundNode>& nodes);

/// served[k] = GTs assigned to UAV k (ascending), gt_uav[i] = serving UAV or -1.
struct Association {
  std::vector<std::vector<int>> served;
  std::vector<int> gt_uav;
  int served_count() const;
};

/// Greedy association: candidate pairs (k, i) with A_ki = 1 sorted by ||h_ki||^2 descending
/// (ties: lower UAV index, then lower GT index); i goes to k if i is free and k has fewer than
/// capacity[k] GTs.
Association greedy_association(const Coverage& gt_coverage, const std::vector<int>& capacity,
                               const ChannelSet& channels);

/// The first rule a caller-given assignment breaks: served[uav][slot] is the culprit
/// (slot = -1 when the whole list of UAV `uav` is at fault, e.g. over capacity).
struct AssignmentViolation {
  int uav = -1;
  int slot = -1;
  std::string message;
};

/// Checks a caller-given assignment: indices in range, one UAV per GT, capacity and coverage.
std::optional<AssignmentViolation> check_assignment(const std::vector<std::vector<int>>& served,
                                                    const Coverage& gt_coverage,
                                                    const std::vector<int>& capacity);

/// Reused storage of the claim rule (claim_owners allocates nothing once it has seen the largest
/// swarm and GT count).
struct ClaimScratch {
  std::vector<int> order, free;
};

/// The planners' GT sets (the SCA planner's, and v2 observation tokens): the UAVs in order of
/// decreasing capacity x coverage (ties by index) each claim, nearest first, up to their
/// capacity of the GTs no earlier UAV claimed. sets[k] holds UAV k's GTs nearest first (ties by
/// index). Throws std::invalid_argument when the per-UAV lists differ in length.
void claim_gts(const std::vector<Vec2>& uav_positions, const std::vector<double>& coverage_m,
               const std::vector<int>& capacity, const std::vector<Vec2>& gts,
               std::vector<std::vector<int>>& sets, ClaimScratch& scratch);
/// The same rule as who claims each GT: owner[i] = the claiming UAV, -1 for none (resized to
/// the GT count; what the v2 tokens read, on the inference path).
void claim_owners(const std::vector<Vec2>& uav_positions, const std::vector<double>& coverage_m,
                  const std::vector<int>& capacity, const std::vector<Vec2>& gts,
                  std::vector<int>& owner, ClaimScratch& scratch);

}  // namespace hetuav

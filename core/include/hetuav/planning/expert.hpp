// The built-in heuristic, heterogeneity-aware expert: deterministic, no learning.
//
// Targets (once per scenario; GTs and Eves do not move): UAVs are taken in order of decreasing
// capacity x coverage (ties: lower index). Each picks, among candidate points (a grid of
// `grid_m` spacing and every GT), the one with the best score
//     min(unclaimed GTs within its coverage, its capacity) - eve_weight * Eves within coverage
//     - travel_weight * distance from its start / D,
// at least `separation_m` from the targets already chosen, and claims up to `capacity` of the
// nearest unclaimed GTs there. The strongest UAV therefore takes the densest cluster, and the
// number of GTs a UAV claims follows its capacity and coverage.
//
// Moves (every slot): UAVs in index order; each scores every action of the space by
//     max(0, distance(next, target) - slack) / (v_max dt) + energy_weight * P(v) / P(0)
// (next = the clipped move) and takes the lowest score (ties: lower action index), skipping
// moves that would come within d_c of a UAV's position (already-decided UAVs: their next one).
// Far from its target a UAV flies toward it; inside `slack` it prefers the energy-efficient
// speeds of the rotary-wing model over hovering.
#pragma once

#include <vector>

#include "hetuav/model/scenario.hpp"
#include "hetuav/policy/actions.hpp"

namespace hetuav {

struct HeuristicExpertOptions {
  double eve_weight = 1.0;       ///< GT-equivalents lost per Eve inside the coverage
  double travel_weight = 0.5;    ///< score lost per area side of travel to the target
  double energy_weight = 0.3;    ///< weight of P(v)/P(0) against the distance term
  double slack_fraction = 0.25;  ///< slack = slack_fraction * coverage radius
  double grid_m = 0.0;           ///< candidate grid spacing; 0: D / 40
  double separation_m = 0.0;     ///< min distance between targets; 0: 2 d_c
  void validate() const;         ///< throws std::invalid_argument naming the bad field
};

class HeuristicExpert {
 public:
  explicit HeuristicExpert(const Scenario& scenario, HeuristicExpertOptions options = {});
  /// Per UAV: the target point and the GTs it claimed there.
  const std::vector<Vec2>& targets() const { return targets_; }
  const std::vector<std::vector<int>>& claims() const { return claims_; }
  /// Action indices for the swarm at `positions` (one per UAV of the scenario).
  std::vector<int> act(const std::vector<Vec2>& positions) const;

 private:
  Scenario scenario_;
  HeuristicExpertOptions options_;
  ActionSpace space_;
  std::vector<Vec2> targets_;
  std::vector<std::vector<int>> claims_;
  std::vector<double> power_ratio_;  ///< P(v_a)/P(0) per action
};

}  // namespace hetuav

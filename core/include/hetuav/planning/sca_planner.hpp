// SCA trajectory planner: the trajectory half of the paper's SCA-S2DC baseline.
//
// Every slot the UAVs' next positions q_k are chosen jointly by successive convex approximation
// (minorise-maximise) of a secrecy-rate-minus-energy surrogate on mean channels, each convex
// step solved by Ipopt; the precoder (S2DC in SCA-S2DC) then serves the slot as for any planner.
//
// Surrogate, for UAV k at q with current position p_k and GT set S_k:
//   S_k(q) = w_sr sum_{i in S_k} [ log2(1 + rho_k g(|q - g_i|)) - log2(1 + rho_k g(|q - e_k|)) ]
//            - w_ec dt P(|q - p_k| / dt) - w_cov sum_{i in S_k} max(0, |q - g_i| - C_k)^2 / C_k^2
// with g the model's mean A2G path gain (LoS-probability weighted, docs/model.md section 4),
// rho_k = Pmax_k M / (|S_k| sigma^2) (matched-filter gain, power split over S_k), e_k the Eve
// nearest q^l (re-chosen each iteration), P the rotary-wing power (section 6), w_sr and w_ec
// the reward weights. S_k: UAVs in order of decreasing capacity x coverage claim up to their
// capacity of the nearest unclaimed GTs (recomputed every slot).
// Convex step l: the smooth part (rates, energy) is replaced by its linearisation at q^l minus
// (L/2)|q - q^l|^2 (a minorant when L bounds its curvature; L is doubled until the true
// surrogate does not decrease, so the iterates are monotone), the coverage hinge is kept
// exactly (concave), and the constraints are
//   |q_k - p_k| <= v_max dt,  q_k in [0, D]^2,
//   2 (q^l_k - q^l_j) . (q_k - q_j) - |q^l_k - q^l_j|^2 >= d_c^2   for nearby pairs,
// the last the tangent restriction of |q_k - q_j| >= d_c (so every iterate keeps the true
// separation). The continuous plan is then rounded to the discrete action space: UAVs in index
// order take the action whose clipped move lands nearest q_k without coming within d_c of
// another UAV's next (decided) or current (undecided) position.
#pragma once

#include <string>
#include <vector>

#include "hetuav/model/scenario.hpp"
#include "hetuav/policy/actions.hpp"

namespace hetuav {

struct ScaPlannerOptions {
  int iterations = 8;                ///< SCA (convex) steps per slot
  double tolerance = 1e-4;           ///< stop when the surrogate gains less (relative)
  double coverage_weight = 1.0;      ///< w_cov, per GT (bit/s/Hz-equivalents at one radius out)
  double energy_weight_scale = 1.0;  ///< multiplies the model's w_ec in the surrogate
  double curvature_initial = 1e-4;   ///< L0 of the proximal term, per m^2
  int ipopt_max_iterations = 100;    ///< per convex step
  void validate() const;             ///< throws std::invalid_argument naming the bad field
};

struct ScaPlan {
  std::vector<Vec2> continuous;       ///< the SCA positions q_k
  std::vector<int> actions;           ///< the discrete actions taken
  std::vector<double> surrogate;      ///< sum_k S_k at q^0 (= the current positions) and each step
  std::vector<std::vector<int>> gts;  ///< S_k of the slot
  int rejected_steps = 0;             ///< convex steps redone with a larger L
  int solver_failures = 0;            ///< convex steps Ipopt did not solve (the iterate is kept)
};

class ScaPlanner {
 public:
  explicit ScaPlanner(const Scenario& scenario, ScaPlannerOptions options = {});
  /// The plan for the swarm at `positions` (one per UAV of the scenario).
  ScaPlan plan(const std::vector<Vec2>& positions) const;
  std::vector<int> act(const std::vector<Vec2>& positions) const { return plan(positions).actions; }
  /// The surrogate sum_k S_k at next positions q (from `positions`, with GT sets `gts`).
  double surrogate(const std::vector<Vec2>& positions, const std::vector<Vec2>& q,
                   const std::vector<std::vector<int>>& gts) const;
  const ScaPlannerOptions& options() const { return options_; }

 private:
  Scenario scenario_;
  ScaPlannerOptions options_;
  ActionSpace space_;
};

}  // namespace hetuav

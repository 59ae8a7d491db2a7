// The RSMA evaluator (docs/model.md sections 6-7): the single source of truth for every SINR, rate,
// secrecy rate and the objective F. S2DC, the baselines, the service and the trainer all call it.
#pragma once

#include <string>
#include <vector>

#include "hetuav/model/association.hpp"
#include "hetuav/model/channel.hpp"

namespace hetuav {

/// One slot's precoding problem: who serves whom, who overhears whom, channels, budgets, noise.
/// Where a problem came from (filled by make_problem): enough to restate it as a /v1/precode
/// request (positions, radii, capacities) and to plot it. Empty for hand-built problems.
struct ProblemGeometry {
  std::vector<Vec2> uav_xy;
  std::vector<double> uav_altitude_m;
  std::vector<double> coverage_m;
  std::vector<int> capacity;
  std::vector<Vec2> gt_xy, eve_xy;
  bool empty() const { return uav_xy.empty(); }
};

struct PrecodingProblem {
  ProblemGeometry geometry;
  int antennas = 2;
  double noise_w = 1e-14;                ///< sigma2
  std::vector<double> max_power_w;       ///< per UAV budget
  std::vector<std::vector<int>> served;  ///< I_k (GT indices)
  Coverage gt_coverage;                  ///< A[k][i]: decides interference at GT i
  Coverage eve_coverage;                 ///< A[k][e]: E_k and interference at Eve e
  ChannelSet channels;                   ///< h_ki, h_ke (watts scale, not normalised)
  int uavs() const { return static_cast<int>(served.size()); }
  int gts() const { return channels.gt.empty() ? 0 : static_cast<int>(channels.gt[0].size()); }
  int eves() const { return channels.eve.empty() ? 0 : static_cast<int>(channels.eve[0].size()); }
  /// E_k: Eves inside UAV k's coverage, ascending.
  std::vector<int> eves_of(int k) const;
  int served_count() const;
  /// Throws std::invalid_argument on inconsistent shapes, bad indices or non-positive numbers.
  void validate() const;
};

/// Size of one convex step of the optimising precoders (S2DC's surrogate, the direct NLP): the
/// number of (rate row, stream) channel terms of every rate of docs/model.md sections 6-7, times
/// M^2 (each term is an M x M quadratic form in a stream's variables). Per served GT the rows of N,
/// B and D; per Eve of its UAV Z, U and one Y per private stream; each row holds the streams of the
/// UAVs whose coverage holds that node; plus M^4 per stream (the dense Hessian block of its M^2
/// variables). Memory and the time of building and solving one convex step grow with it (an upper
/// bound: with M = 2 the total covariances shrink it by far).
double convex_step_size(const PrecodingProblem& problem);

/// Builds the problem of a slot from geometry, channels and an association.
PrecodingProblem make_problem(const ModelParams& params, const std::vector<Uav>& uavs,
                              const std::vector<Vec2>& uav_positions,
                              const std::vector<GroundNode>& gts,
                              const std::vector<GroundNode>& eves, ChannelSet channels,
                              std::vector<std::vector<int>> served);

/// Precoders of one UAV: the common stream and one private stream per served GT, in the order
/// of PrecodingProblem::served[k].
struct UavPrecoders {
  CVec common;
  std::vector<CVec> priv;
  double power() const;
};
using Precoders = std::vector<UavPrecoders>;

/// Zero precoders with the problem's shapes (every UAV silent).
Precoders zero_precoders(const PrecodingProblem& problem);
/// Throws std::invalid_argument unless `p` has the problem's shapes.
void check_shapes(const PrecodingProblem& problem, const Precoders& p);

struct GtEval {
  int uav = -1;                  ///< serving UAV, -1 if unserved
  double common_sinr = 0.0;      ///< gc_i
  double private_sinr = 0.0;     ///< gp_i
  double common_rate = 0.0;      ///< Rc_i
  double private_rate = 0.0;     ///< Rp_i
  double private_secrecy = 0.0;  ///< Sp_i
  double secrecy = 0.0;          ///< S_i = Sc_k / |I_k| + Sp_i
};

/// What Eve e overhears from UAV k (e in E_k).
struct EveLinkEval {
  int uav = 0;
  int eve = 0;
  double common_sinr = 0.0;          ///< ec_e
  double common_rate = 0.0;          ///< Rc_e
  std::vector<double> private_sinr;  ///< ep_e,i for i in I_k (order of served[k])
  std::vector<double> private_rate;  ///< Rp_e,i
};

struct UavEval {
  double power_w = 0.0;
  double min_gt_common_rate = 0.0;   ///< min_{i in I_k} Rc_i (0 if I_k empty)
  double max_eve_common_rate = 0.0;  ///< max_{e in E_k} Rc_e (0 if E_k empty)
  double common_secrecy = 0.0;       ///< Sc_k
};

struct Evaluation {
  std::vector<GtEval> gts;
  std::vector<EveLinkEval> eve_links;
  std::vector<UavEval> uavs;
  int served = 0;
  double objective = 0.0;    ///< F = min over served GTs of S_i (0 when none is served)
  double sum_secrecy = 0.0;  ///< r_sr = sum over served GTs of S_i
  /// Common-secrecy constraint Rc_i >= Rc_e for all i in I_k, e in E_k: the largest violation
  /// max(Rc_e - Rc_i, 0) in bit/s/Hz (0 when satisfied).
  double common_violation = 0.0;
  /// Power: the largest relative excess max(P_k / Pmax_k - 1, 0).
  double power_violation = 0.0;
  bool common_constraint_ok(double tol = 1e-6) const { return common_violation <= tol; }
  /// max over the Eves of UAV k of Rp_e,j for its j-th private stream (0 without Eves).
  double max_eve_private_rate(int k, std::size_t j) const;
  bool power_ok(double tol = 1e-6) const { return power_violation <= tol; }
};

/// Received power of every stream at every node, the only thing rates depend on:
/// gt[k][i][s] and eve[k][e][s] with s = 0 the common stream and s = 1 + j the private stream of
/// served[k][j]. For vectors a = |h^H p|^2; for SDR matrices a = h^H W h.
struct StreamGains {
  std::vector<std::vector<std::vector<double>>> gt;
  std::vector<std::vector<std::vector<double>>> eve;
  std::vector<double> power_w;  ///< per UAV transmit power
};
StreamGains gains_of(const PrecodingProblem& problem, const Precoders& precoders);
/// Recomputes UAV k's entries of `gains` (from gains_of of the same problem) after its
/// precoders changed: the result equals gains_of(problem, precoders).
void update_gains(const PrecodingProblem& problem, const Precoders& precoders, int k,
                  StreamGains& gains);

/// Evaluates every SINR and rate of docs/model.md sections 6-7 for the given precoders.
Evaluation evaluate(const PrecodingProblem& problem, const Precoders& precoders);
/// The same from stream gains (shapes as gains_of produces; silent UAVs are ignored).
Evaluation evaluate_gains(const PrecodingProblem& problem, const StreamGains& gains);

}  // namespace hetuav

// S2DC: the secrecy precoder of docs/model.md section 8 (SDR + difference-of-convex iterations +
// exact rank-one penalty), solving all UAVs jointly; each convex step is solved by Ipopt.
//
// Formulation (noise-normalised: h' = h sqrt(Pmax_k) / sigma, W' = W / Pmax_k, tr-budget 1):
// - PSD constraint, M = 2 (psd_form kAuto, the default): every stream matrix is given to Ipopt
//   as W itself (W_00, W_11 >= 0, Re W_10, Im W_10), so every rate term tr(h h^H W) is linear
//   and the convex step stays convex; W >= 0 is its second-order cone t >= |u| (t = tr W / 2,
//   u = ((W_00 - W_11) / 2, W_10)), one row 2 det W / tr W = t - |u|^2 / t >= 0 per matrix: a
//   concave function (quadratic-over-linear subtracted), so the row is a convex constraint.
//   In the Cholesky form below every lower bound X(W) >= y is a concave constraint in L (X is a
//   convex quadratic there), which Ipopt meets with Hessian shifts and short steps; on the
//   expert-motion table the cone form was 4-20 % faster at N_K = 2, 4, 10 and on paper-4uav
//   (docs/bench-precode.md). Its Lagrangian Hessian reaches Ipopt sign-safe (convex_hessian):
//   each row's multiplier clipped to the sign that makes the row's curvature PSD, so Ipopt's
//   wrong-signed multipliers while it iterates do not make the convex step look nonconvex.
// - PSD constraint, other M (and psd_form kCholesky): every stream matrix is given to Ipopt
//   as its Cholesky factor W = L L^H, L complex M x M lower triangular with a real diagonal
//   >= 0 (M^2 real variables; the entries above the diagonal and the diagonal's imaginary
//   parts are fixed at 0), so W is PSD by construction and any rank is reachable, for any M. The
//   convex step in W becomes a smooth problem in L; the map L -> W is one to one on positive
//   definite W, so the problem has no gauge directions (a full factor V has one: V Q for any
//   unitary Q gives the same W, making every Hessian singular; `psd_form = kFactor` keeps that form
//   for comparison: it needs about twice the Ipopt time for a lower F). Iterates are kept as
//   canonical Cholesky factors.
// - DC: GT rates keep log(S + N) and replace log(N) by its tangent; Eve rates replace log(S + N)
//   by its tangent and keep -log(N). Each concave log(affine) gets a slack y <= affine(W), y >= 1.
// - Epigraph: phi <= Sc_k / |I_k| + Rp_i^lb - sigma_ki for every served GT, c_k <= Rc_i^lb -
//   tau_k, tau_k >= Rc_e^ub, sigma_ki >= Rp_e,i^ub, c_k, tau_k, sigma_ki >= 0. Because c_k >= 0,
//   every iterate satisfies the common-secrecy constraint Rc_i >= Rc_e.
// - [x]+ terms: a UAV whose common secrecy is not positive at the iterate has its common stream
//   switched off (W_c = 0, so Rc_i = Rc_e = 0 and the constraint holds); a GT whose private
//   secrecy is clipped at 0 contributes 0 (the tight minorant of [x]+ there). Every surrogate is
//   therefore a minorant of the true objective, tight at the iterate: the true penalised
//   objective never decreases (steps that would decrease it are rejected and end the start,
//   once the escape step, the end of the relaxed phase and a cold re-solve have been tried).
//   Exception: at F = 0 clipped private terms keep their unclipped rates (a looser minorant) so
//   the iterations can leave the flat region; F cannot fall below 0 there.
// - Rank one: the objective adds mu * sum_W (v^H W v - tr W) with v the principal eigenvector of
//   the iterate. The penalty weight: 0 in a relaxed phase (plain SDR-DC) until those steps
//   stall with a rank-one residual above target, then mu0, growing geometrically
//   (mu <- min(growth * mu, mu_max)) after every step.
// - Acceleration: tangent steps shrink Eve leakage by a bounded factor per step, so plain DC
//   creeps; after each step the move is extrapolated (factors 2, 8, 64, ... of it) while the
//   true penalised objective improves.
// - Stages: every start gets `probe_iterations` DC iterations, the `finalists` most promising
//   continue to `max_iterations` (starts that converged in the probe or met another finalist's
//   iterate there are skipped), then (optionally) the exact direct NLP polishes the best
//   rank-one answer. The starts of a stage run concurrently on `threads` threads. Where every
//   answer ends at F = 0, the direct NLP also runs from the starts (flat_fallback).
// - Starts: SLNR and null-steering (zf) beams with the common stream off, matched filter with
//   and without a common stream, and the caller's warm start, all scaled into the budget; the
//   best F is kept.
#pragma once

#include <optional>

#include "hetuav/precoding/precoder.hpp"

namespace hetuav {

/// How a convex step's PSD matrices reach Ipopt: W = V V^H with V a full M x M factor
/// (kFactor), or W = L L^H with L lower triangular with a real diagonal >= 0 (kCholesky), or
/// (kAuto) with M = 2 W itself with its cone row (convex steps stay convex), else kCholesky.
enum class S2dcPsdForm { kFactor, kCholesky, kAuto };

struct S2dcOptions {
  int max_iterations = 30;       ///< DC iterations per start
  double tolerance = 1e-4;       ///< stop when the relative improvement of F is below this
  double penalty_initial = 0.1;  ///< mu0, bit/s/Hz per unit of normalised power
  double penalty_growth = 2.0;   ///< mu_{l+1} = growth * mu_l
  double penalty_max = 100.0;    ///< cap on mu
  double rank_tolerance = 1e-3;  ///< target rank-one residual for "converged"
  /// Relaxed phase first: mu = 0 (the plain SDR-DC iterations) until they stall (a small gain
  /// or a rejected step) with a rank-one residual above rank_tolerance; only then the penalty
  /// starts at penalty_initial and grows. A penalty from the first step locks every beam's
  /// direction early (it charges mu |w|^2 sin^2 of any rotation) and ends in worse optima.
  bool relaxed_phase = true;
  std::optional<double> deadline_ms;  ///< wall-clock budget from the call; none by default
  double mrt_common_fraction = 0.3;   ///< common-stream share of the matched-filter start
  /// After each accepted DC step V -> V + D, also try V + 2 D, then V + 8 D, 64 D, ... (each
  /// trial multiplies the last accepted move by the next of 4, 8, ..., 64) while the true
  /// penalised objective improves (accelerated MM: monotonicity is kept, steps are fewer).
  bool extrapolate = true;
  /// DC iterations every start gets before only the finalists continue.
  int probe_iterations = 3;
  /// Starts that continue to max_iterations after the probe, the most promising first (by the
  /// better of their best rank-one F and their SDR iterate's F). A start with a common stream
  /// often climbs slowly at first and ends far above the others, so one finalist is myopic.
  /// Only starts that can go on count (not converged in the probe), and a start whose probe
  /// iterate equals a finalist's (relative 1e-6: SLNR and null-steering beams often meet) is
  /// passed over for the next.
  int finalists = 3;
  /// With finalists >= 2: when no finalist still has a common stream on after the probe, the
  /// most promising start that has one replaces the last finalist.
  bool common_finalist = true;
  /// Threads one call spreads the starts of a stage over, the caller included (1: serial). The
  /// starts are independent, so the answer does not depend on it; helpers are process-wide and
  /// a call that finds them busy (another call is using them) runs its starts serially.
  int threads = 2;
  /// Finish with the exact direct NLP over the rank-one vectors, started at the S2DC answer,
  /// kept only if it raises F (a local polish; DC steps converge linearly near the optimum).
  bool polish = true;
  int polish_max_iterations = 300;
  /// Answers the polish starts from: the best distinct answers of this many starts, polished
  /// concurrently on `threads` threads; the best polished answer is returned.
  int polish_candidates = 2;
  /// The polish starts at the S2DC answer with small bound pushes and Ipopt's barrier at
  /// polish_mu_init (it then stays near that local optimum); false: Ipopt's cold defaults
  /// (bound push 1e-2, mu_init 0.1), which move the start away first. On the population's first 20
  /// random problems the warm polish ended higher on 7 and lower on 1.
  bool polish_warm_start = true;
  double polish_mu_init = 1e-4;
  /// How each convex step's PSD matrices are given to Ipopt (see the header comment).
  S2dcPsdForm psd_form = S2dcPsdForm::kAuto;
  /// With M = 2, each UAV's total covariance T_k = sum_s W_ks is M^2 more variables of every
  /// convex step and of the polish (tied to the streams by M^2 equalities: linear in the cone
  /// form, quadratic in the polish's vectors), and the rows where a UAV's streams enter together
  /// through one channel (the interference it causes, what its Eves receive) hold T_k instead,
  /// where that is smaller (precoding_common.hpp, NlpBuilder). The same problems with sparser KKT
  /// systems: per-iteration cost 13-30 % lower at N_K = 4..10 (docs/bench-precode.md).
  bool total_covariance_blocks = true;
  /// Cone form (M = 2): each convex step's Lagrangian Hessian is given to Ipopt with every
  /// row's multiplier clipped to the sign under which its curvature is positive semidefinite
  /// (exact where the multipliers have those signs, as a convex problem's do at its solution;
  /// nlp::QuadLogNlp::set_convex_hessian). With the exact Hessian, Ipopt's multipliers of the
  /// log rows often start with the wrong sign, the convex step's Hessian is then indefinite
  /// and Ipopt shifts it (up to 1e6, then steps of 1e-3): 22 % of the DC steps' iterations on
  /// 6 paper-4uav slots, 0.6 % with this on. Measured A/B (`hetuav-bench --s2dc-b`, 20 slots):
  /// expert motion, seeds 30 and 40, per-slot time -0..-10 % and mean F equal or higher (up to
  /// +10 % on paper-4uav and scale-2, seed 40); the warm-started paper-4uav episode -16 %; with
  /// few GTs (random motion, seed 30) scale-2 +20 %; the population's F sum 1125.68 ->
  /// 1124.54 (3 instances up, 3 down).
  bool convex_hessian = true;
  bool use_slnr_start = true;
  bool use_mrt_starts = true;
  int ipopt_max_iterations = 60;  ///< per convex step (a step that needs more is discarded)
  /// Per trial step (the common-stream trial and the revival, whose start is infeasible): a
  /// trial that Ipopt cannot make feasible within this many iterations is dropped (the start
  /// goes on from its repaired start) instead of taking ipopt_max_iterations in restoration.
  /// 20 made the expert's warm-started paper-4uav episode's p90 338 -> 258 ms (median equal),
  /// but lost F on the population (F sum 1125.68 -> 1119.64; 80: 3.57 -> 0.91): the
  /// trials that win there need their iterations. Default: ipopt_max_iterations' value.
  int trial_max_iterations = 60;
  double ipopt_tolerance = 1e-6;  ///< Ipopt tol per step, the floor (see below)
  /// Each step's Ipopt tol is max(ipopt_tolerance, ipopt_relative_tolerance * |J|), J the true
  /// penalised objective at the step's start (0: always ipopt_tolerance). The outer loop stops
  /// at a relative gain of `tolerance`; solving each surrogate to an absolute 1e-6 where F is
  /// large spends Ipopt iterations that no accepted step needs (the monotone safeguard still
  /// rejects any step that lowers J).
  double ipopt_relative_tolerance = 1e-4;
  /// Ipopt's initial barrier parameter: each step starts at a feasible point near its optimum.
  double ipopt_mu_init = 1e-3;
  /// Start each step's solve from the previous step's multipliers when the surrogate has the
  /// same layout (same streams on), with Ipopt's barrier at ipopt_warm_mu_init.
  bool ipopt_warm_duals = true;
  double ipopt_warm_mu_init = 1e-5;
  /// A step whose answer is rejected (or whose solve fails) after a warm-multiplier start or
  /// at Ipopt's iteration limit is solved once more from Ipopt's cold barrier (ipopt_mu_init)
  /// with this iteration budget before the start stops; 0: no retry.
  int cold_retry_iterations = 150;
  /// Revival of common streams (0: off, the default). Without a deadline, a start that sits at
  /// F = 0 with a served UAV's common stream off gets a copy (named `<start>_revived`): in each
  /// stage, the copy's first step taken at F = 0 (outside the common-stream trial) is tried
  /// with those streams on at this fraction of the UAV's power, along the generalised
  /// eigenvector of its GTs' channels against its Eves' (kept only if it ends feasible and no
  /// worse). An off common stream never turns on by itself, and a UAV whose GTs cannot out-rate
  /// its Eves privately then holds F at 0. The copies run beside the starts: the finalists and
  /// polish candidates are still picked from the starts themselves; of the copies whose revival
  /// was accepted, the most promising is one more finalist and the best is one more polish
  /// candidate when it ends above the last one. So without a deadline F is never lower than
  /// with the option off; with a deadline no copies run (they would take the starts' time).
  /// Off by default for its cost: 0.05 raised F on 11 of the first 80 population
  /// instances (none lower) at +25 % median time, but on expert-motion slots F barely moved for
  /// +17-103 % time (docs/bench-precode.md, "Flat region").
  double revive_common_fraction = 0.0;
  /// Flat-region fallback: when every answer of the starts (polished too) ends at F = 0, the
  /// direct NLP also runs from each start itself, from Ipopt's cold barrier, for at most
  /// flat_fallback_iterations Ipopt iterations per start; an answer with F > 0 (and above any
  /// revived copy's) is returned instead, with the message "every answer at F = 0; ...", the
  /// status of its solve (`converged`, or `max_iterations` at the iteration limit) and
  /// chosen_start `<start>_fallback`. Skipped once the deadline is reached. A DC path stuck at
  /// F = 0 sits where its rates are stationary (a UAV whose GTs cannot out-rate its Eves
  /// privately, its common stream off); the exact NLP from the starts can still leave it
  /// (population instance 65: 0 -> 0.106). Costs a direct-NLP run, only where S2DC
  /// ends at 0.
  bool flat_fallback = true;
  int flat_fallback_iterations = 500;
  void validate() const;  ///< throws std::invalid_argument naming the bad field
};

/// Extra diagnostics of an S2DC run (beyond PrecodeReport).
struct S2dcDiagnostics {
  struct StartTrace {
    std::string start;  ///< slnr | zf | zf_common | mrt | mrt_common | warm, or one with `_revived`
                        ///< (revive_common_fraction)
    std::vector<double> objective;           ///< F(W) of the SDR iterates (first = the start)
    std::vector<double> penalised_before;    ///< J_mu_l(W^l) for each step l
    std::vector<double> penalised_after;     ///< J_mu_l(W^{l+1}) for each accepted step l
    std::vector<double> mu;                  ///< mu_l of each step
    std::vector<int> step_ipopt_iterations;  ///< Ipopt iterations of each step
    std::vector<std::string> step_status;    ///< Ipopt outcome of each step
    int rejected_steps = 0;
    int ipopt_iterations = 0;
    double final_objective = 0.0;  ///< F of the rank-one vectors recovered at the end
    double ms = 0.0;               ///< wall time of this start's DC iterations
    std::string stop_reason;
  };
  std::vector<StartTrace> starts;
  std::string chosen_start;  ///< the start of the answer (`<start>_fallback`: flat_fallback's)
  int polish_ipopt_iterations = 0;  ///< Ipopt iterations of the direct-NLP polish (0: none)
  double polish_ms = 0.0;           ///< wall time of the polish
  bool polish_improved = false;
  int fallback_ipopt_iterations = 0;  ///< Ipopt iterations of the flat-region fallback (0: none)
};

class S2dcPrecoder final : public Precoder {
 public:
  explicit S2dcPrecoder(S2dcOptions options = {});
  std::string_view name() const override { return "s2dc"; }
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) override;
  /// As precode, also filling per-start diagnostics.
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start,
                        S2dcDiagnostics* diagnostics);
  const S2dcOptions& options() const { return options_; }

 private:
  S2dcOptions options_;
};

/// SLNR beams (common stream off): for GT i of UAV k the generalised eigenvector of h h^H
/// against sigma2/Pmax I + sum over Eves of k and the other GTs of k of h h^H, equal power.
Precoders slnr_beams(const PrecodingProblem& problem);

}  // namespace hetuav

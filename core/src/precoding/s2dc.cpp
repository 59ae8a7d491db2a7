#include "hetuav/precoding/s2dc.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

#include "hetuav/model/random.hpp"
#include "nlp/quad_log_nlp.hpp"
#include "precoding/precoding_common.hpp"

namespace hetuav {
namespace {

// Relative distance under which two probe iterates count as one path (finalist picking).
constexpr double kSamePathTolerance = 1e-6;

using namespace detail;

using nlp::CMat;
using nlp::QuadLogNlp;
using nlp::QuadLogRow;
using Clock = std::chrono::steady_clock;
constexpr double kLn2 = std::numbers::ln2;

struct Surrogate {
  std::unique_ptr<QuadLogNlp> nlp;
  std::vector<std::vector<int>> block;  // block[k][s], -1 if not a variable
};

struct StepInputs {
  const PrecodingProblem* np;
  const Iterate* it;
  const Evaluation* ev;
  double mu;
  std::vector<bool> common_on;             // per UAV
  std::vector<std::vector<bool>> priv_on;  // per UAV, per served GT
  nlp::BlockForm form = nlp::BlockForm::kFactor;
  bool totals = true;          // S2dcOptions::total_covariance_blocks
  bool convex_hessian = true;  // S2dcOptions::convex_hessian (kHermitian only)
};

// The surrogate's objective: minimise -phi + mu * sum_W tr(W (I - v v^H)), v the iterate's
// principal eigenvector (any unit vector for a zero matrix: the served GT's channel direction).
QuadLogRow penalised_objective(const StepInputs& in, const NlpBuilder& nb,
                               const std::vector<std::vector<bool>>& variable, int phi) {
  const PrecodingProblem& np = *in.np;
  const Iterate& it = *in.it;
  const int K = np.uavs();
  const int M = np.antennas;
  QuadLogRow f;
  f.linear.emplace_back(phi, -1.0);
  for (int k = 0; k < K; ++k)
    for (std::size_t s = 0; s < variable[static_cast<std::size_t>(k)].size(); ++s) {
      const int b = nb.block(k, static_cast<int>(s));
      if (b < 0) continue;
      const CMat& V = it[static_cast<std::size_t>(k)][s];
      CMat v;
      if (V.squaredNorm() > 0.0) {
        lambda_max(V, &v);
      } else {
        const auto& served = np.served[static_cast<std::size_t>(k)];
        const auto& h = np.channels.gt[static_cast<std::size_t>(k)]
                                      [static_cast<std::size_t>(served[s == 0 ? 0 : s - 1])];
        v = h.norm() > 0.0 ? CMat(h / h.norm()) : CMat(CMat::Identity(M, 1));
      }
      f.quad.emplace_back(b, in.mu * (CMat::Identity(M, M) - v.col(0) * v.col(0).adjoint()));
    }
  return f;
}

// The convex surrogate of one DC step at the iterate W^l (see s2dc.hpp for the formulation).
// Every scalar starts at its tight value at W^l, so the start is feasible and its objective is
// the true objective.
Surrogate build_surrogate(const StepInputs& in) {
  const PrecodingProblem& np = *in.np;
  const Iterate& it = *in.it;
  const Evaluation& ev = *in.ev;
  const int K = np.uavs();
  const int M = np.antennas;
  const RsmaTerms T{np};

  std::vector<std::vector<bool>> variable(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const std::size_t n = np.served[uk].size();
    variable[uk].assign(n + 1, n > 0);
    if (n > 0) variable[uk][0] = in.common_on[uk];
  }
  NlpBuilder nb(np, variable, M, in.form, nullptr, in.totals);
  // -log2 X for a concave log2 X (kept exactly): a slack y <= X / X(W^l), started at 1.
  auto minus_log = [&](QuadLogRow& row, const Affine& X) {
    const double xl = X.value(it);
    nb.add_log(row, X, xl, xl, /*upper=*/true, -1.0);
  };
  auto tangent = [&](QuadLogRow& row, const Affine& X) {
    nb.add_tangent(row, X, X.value(it), 1.0);
  };

  // An Eve's rate bound: tangent(log2 U_e) - log2 X <= bound, X = Z_e (common) or Y_ej (private).
  auto eve_row = [&](int k, int e, const Affine& X, int bound) {
    QuadLogRow r;
    tangent(r, T.eve_U(k, e));
    minus_log(r, X);
    r.linear.emplace_back(bound, -1.0);
    r.hi = 0.0;
    nb.row(std::move(r));
  };

  const int phi = nb.scalar(-nlp::kInf, nlp::kInf, 0.0);
  double phi_start = std::numeric_limits<double>::infinity();
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const auto& served = np.served[uk];
    const int n = static_cast<int>(served.size());
    if (n == 0) continue;
    const std::vector<int> eves = np.eves_of(k);

    // Common part: c + tau - log2 B_i + tangent(log2 N_i) <= 0 per GT and
    // tangent(log2 U_e) - log2 Z_e - tau <= 0 per Eve.
    int c = -1, tau = -1;
    double c_start = 0.0;
    if (in.common_on[uk]) {
      const double tau_start = ev.uavs[uk].max_eve_common_rate;
      c_start = std::max(0.0, ev.uavs[uk].min_gt_common_rate - tau_start);
      c = nb.scalar(0.0, nlp::kInf, c_start);
      if (!eves.empty()) tau = nb.scalar(0.0, nlp::kInf, tau_start);
      for (int i : served) {
        QuadLogRow r;
        r.linear.emplace_back(c, 1.0);
        if (tau >= 0) r.linear.emplace_back(tau, 1.0);
        minus_log(r, T.gt_B(k, i));
        tangent(r, T.gt_N(k, i));
        r.hi = 0.0;
        nb.row(std::move(r));
      }
      for (int e : eves) eve_row(k, e, T.eve_Z(k, e), tau);
    }

    // Private parts: sigma >= tangent(log2 U_e) - log2 Y_ej per Eve, and the epigraph row
    // phi - c/n - (log2 N_i - tangent(log2 D_i) - sigma) <= 0 (private part dropped when the
    // GT's private secrecy is clipped at 0 at the iterate).
    for (int j = 0; j < n; ++j) {
      const int i = served[static_cast<std::size_t>(j)];
      QuadLogRow obj;
      obj.linear.emplace_back(phi, 1.0);
      double s_start = c_start / n;
      if (c >= 0) obj.linear.emplace_back(c, -1.0 / n);
      if (in.priv_on[uk][static_cast<std::size_t>(j)]) {
        int sigma = -1;
        double sigma_start = 0.0;
        if (!eves.empty()) {
          sigma_start = ev.max_eve_private_rate(k, static_cast<std::size_t>(j));
          sigma = nb.scalar(0.0, nlp::kInf, sigma_start);
          for (int e : eves) eve_row(k, e, T.eve_Y(k, e, j), sigma);
        }
        minus_log(obj, T.gt_N(k, i));
        tangent(obj, T.gt_D(k, i, j));
        if (sigma >= 0) obj.linear.emplace_back(sigma, 1.0);
        s_start += ev.gts[static_cast<std::size_t>(i)].private_rate - sigma_start;
      }
      obj.hi = 0.0;
      nb.row(std::move(obj));
      phi_start = std::min(phi_start, s_start);
    }
  }

  QuadLogRow f = penalised_objective(in, nb, variable, phi);
  Surrogate sg;
  sg.block = nb.blocks();
  sg.nlp = nb.build(std::move(f), it);
  sg.nlp->set_convex_hessian(in.convex_hessian && in.form == nlp::BlockForm::kHermitian);
  // phi starts at its tight value (scalar 0).
  std::vector<double> x0(static_cast<std::size_t>(sg.nlp->n()));
  sg.nlp->start(x0.data());
  x0[static_cast<std::size_t>(sg.nlp->scalar_index(phi))] =
      std::isfinite(phi_start) ? phi_start : 0.0;
  sg.nlp->set_start_vector(x0);
  return sg;
}

nlp::BlockForm block_form(S2dcPsdForm f, int antennas) {
  switch (f) {
    case S2dcPsdForm::kFactor:
      return nlp::BlockForm::kFactor;
    case S2dcPsdForm::kCholesky:
      return nlp::BlockForm::kCholesky;
    case S2dcPsdForm::kAuto:
      break;
  }
  return antennas == 2 ? nlp::BlockForm::kHermitian : nlp::BlockForm::kCholesky;
}

// ---------------------------------------------------------------------------------------------
// One start: DC iterations until convergence, the iteration budget or the deadline.

struct StartOutcome {
  Iterate it;
  S2dcDiagnostics::StartTrace trace;
  std::vector<double> recovered;  // F of the rank-one recovery of every accepted iterate
  Precoders best;                 // the best rank-one recovery along the way
  Evaluation best_ev;
  double best_residual = 0.0;
  double mu = 0.0;  // penalty weight of the next step
  bool converged = false;
  bool hit_deadline = false;
  bool revived = false;  // a revived step (run_start's `revive`) was accepted
  int iterations = 0;
};

// Whether two iterates hold the same stream matrices: every canonical factor within `relative`
// of the other's (Frobenius norm). Two starts that reach the same iterate in the probe go on
// along the same path.
bool same_iterate(const Iterate& a, const Iterate& b, double relative) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].size() != b[k].size()) return false;
    for (std::size_t s = 0; s < a[k].size(); ++s)
      if ((a[k][s] - b[k][s]).norm() >
          relative * std::max({a[k][s].norm(), b[k][s].norm(), 1e-300}))
        return false;
  }
  return true;
}

// Switches off common streams whose common secrecy is not positive (or that carry no power).
void sanitise_common(const PrecodingProblem& np, Iterate& it, Evaluation& ev) {
  bool changed = false;
  for (std::size_t k = 0; k < it.size(); ++k) {
    if (np.served[k].empty()) continue;
    const bool off = it[k][0].squaredNorm() <= 1e-10 ||
                     ev.uavs[k].min_gt_common_rate - ev.uavs[k].max_eve_common_rate < 0.0;
    if (off && it[k][0].squaredNorm() > 0.0) {
      it[k][0].setZero();
      changed = true;
    }
  }
  if (changed) ev = evaluate_gains(np, gains_of_iterate(np, it));
}

// diagonal * I + sum over UAV k's Eves of g_e g_e^H: the leakage side of a generalised
// eigenproblem (common_direction, slnr_beams).
CMat eve_gram(const PrecodingProblem& p, int k, double diagonal) {
  const int M = p.antennas;
  CMat B = diagonal * CMat::Identity(M, M);
  for (int e : p.eves_of(k)) {
    const CVec& g = p.channels.eve[static_cast<std::size_t>(k)][static_cast<std::size_t>(e)];
    B += g * g.adjoint();
  }
  return B;
}

// Unit direction of UAV k's common stream that favours its GTs over its Eves: the principal
// generalised eigenvector of (sum_i h_i h_i^H, I + sum_e g_e g_e^H) (noise-normalised channels),
// by power iteration on B^{-1} A (only a trial direction: the step reshapes W_c). Empty when the
// UAV serves no GT.
CVec common_direction(const PrecodingProblem& np, int k) {
  const auto uk = static_cast<std::size_t>(k);
  if (np.served[uk].empty()) return {};
  const int M = np.antennas;
  CMat A = CMat::Zero(M, M);
  CVec v = CVec::Zero(M);
  for (int i : np.served[uk]) {
    const CVec& h = np.channels.gt[uk][static_cast<std::size_t>(i)];
    A += h * h.adjoint();
    v += h;
  }
  const auto ldlt = eve_gram(np, k, 1.0).ldlt();
  for (int r = 0; r < 100; ++r) {
    const CVec Av = A * v;
    CVec next = ldlt.solve(Av);
    const double n = next.norm();
    if (!(n > 0.0) || !next.allFinite()) return {};
    v = next / n;
  }
  return v;
}

// The start `it` with every served UAV's common stream that is off turned on at `fraction` of
// the UAV's power along common_direction (the private streams scaled to make room); nullopt when
// no such stream is off. See S2dcOptions::revive_common_fraction.
std::optional<Iterate> revived(const PrecodingProblem& np, const Iterate& it, double fraction) {
  Iterate rev = it;
  bool any = false;
  for (std::size_t k = 0; k < it.size(); ++k) {
    if (np.served[k].empty() || it[k].empty() || it[k][0].squaredNorm() > 1e-10) continue;
    const CVec v = common_direction(np, static_cast<int>(k));
    if (v.size() == 0) continue;
    rev[k][0].setZero();
    rev[k][0].col(0) = std::sqrt(fraction) * v;
    for (std::size_t st = 1; st < rev[k].size(); ++st) rev[k][st] *= std::sqrt(1.0 - fraction);
    project_power(rev[k]);
    any = true;
  }
  if (!any) return std::nullopt;
  return rev;
}

// One start's DC iterations: the loop's state, and each step's parts as the steps of the loop.
// `trial`, when given, is the start before its common streams were repaired or switched off
// (a common stream whose secrecy is negative breaks Rc_i >= Rc_e): the first step is solved
// from it, its common rows infeasible at the start (Ipopt starts infeasible), and kept only if
// it ends feasible and at least as good as `it`. Otherwise the iterations go on from `it`. This
// lets a common stream turn toward a direction where it has positive secrecy instead of being
// lost at the start (it never turns on again).
class StartRun {
 public:
  StartRun(const PrecodingProblem& problem, const PrecodingProblem& np, Iterate it,
           const S2dcOptions& o, std::optional<Clock::time_point> deadline, std::string name,
           double mu0, const Iterate* trial, double revive)
      : t_start_(Clock::now()),
        problem_(problem),
        np_(np),
        o_(o),
        deadline_(deadline),
        revive_(revive),
        form_(block_form(o.psd_form, np.antennas)),
        it_(std::move(it)),
        mu_(mu0) {
    canonical(it_);
    out_.trace.start = std::move(name);
    ev_ = evaluate_gains(np_, gains_of_iterate(np_, it_));
    sanitise_common(np_, it_, ev_);
    out_.trace.objective.push_back(ev_.objective);
    record(it_);
    if (trial) start_common_trial(*trial);
  }

  StartOutcome run(int max_iterations) {
    for (int l = 0; l < max_iterations; ++l) {
      const Step s = step();
      if (s == Step::kStop) break;
      if (s == Step::kRedo) --l;  // a failed trial is retried from `it` without using up a step
      if (s == Step::kAccepted) mu_ = std::min(mu_ * o_.penalty_growth, o_.penalty_max);
    }
    if (out_.trace.stop_reason.empty()) out_.trace.stop_reason = "max_iterations";
    out_.trace.ms = std::chrono::duration<double, std::milli>(Clock::now() - t_start_).count();
    out_.it = std::move(it_);
    out_.mu = mu_;
    return std::move(out_);
  }

 private:
  // What one pass of the loop did: an accepted step (the penalty grows), a step used up without
  // growing the penalty, a trial dropped (the pass does not count), or the end of the start.
  enum class Step { kAccepted, kUsed, kRedo, kStop };

  // One DC step: its surrogate at `from`, solved; the candidate accepted or rejected.
  Step step() {
    if (deadline_ && Clock::now() >= *deadline_) return stop_at_deadline();
    maybe_start_revival();
    const Iterate& from = use_trial_ ? trial_it_ : it_;
    const Evaluation& from_ev = use_trial_ ? trial_ev_ : ev_;
    StepInputs in = step_inputs(from, from_ev);
    std::vector<std::vector<bool>> flags = in.priv_on;
    flags.push_back(in.common_on);
    Surrogate sg = build_surrogate(in);
    // This solve is the cold retry of the previous attempt (one retry per step).
    const bool retrying = std::exchange(cold_retry_, false);
    const bool warm_duals = o_.ipopt_warm_duals && duals_ && flags == duals_flags_ && !retrying;
    const nlp::SolverOptions so = step_solver_options(from, from_ev, retrying, warm_duals);
    std::vector<double> x0(static_cast<std::size_t>(sg.nlp->n()));
    sg.nlp->start(x0.data());
    const double surrogate_start = sg.nlp->f(x0.data());
    const nlp::SolveResult res = nlp::solve(*sg.nlp, so);
    out_.trace.ipopt_iterations += res.iterations;
    if (!res.x.empty()) {
      duals_ = res.multipliers;
      duals_flags_ = std::move(flags);
    }
    out_.trace.step_ipopt_iterations.push_back(res.iterations);
    out_.trace.step_status.push_back(nlp::to_string(res.status));
    if (res.status == nlp::SolveStatus::kTimeLimit) return stop_at_deadline();
    const Retry retry{retrying, warm_duals, res.status};
    if (res.x.empty()) {
      if (use_trial_) return drop_trial();
      if (retry_cold(retry)) return Step::kUsed;
      out_.trace.stop_reason = std::string("solver failed: ") + nlp::to_string(res.status);
      return Step::kStop;
    }
    Iterate next = candidate(from, sg, res);
    Evaluation next_ev = evaluate_gains(np_, gains_of_iterate(np_, next));
    const double before = penalised(ev_, it_);
    const double after = penalised(next_ev, next);
    out_.trace.mu.push_back(mu_);
    out_.trace.penalised_before.push_back(before);
    const double slack = 1e-7 * std::max(1.0, std::abs(before));
    if (!(after >= before - slack) || next_ev.common_violation > 1e-7) {
      out_.trace.penalised_after.push_back(after);
      return reject(retry);
    }
    const double surrogate_gain = surrogate_start - res.objective;
    return accept(from, std::move(next), std::move(next_ev), before, after, surrogate_gain);
  }

  // The rank-one recovery of an accepted iterate: the precoders one would transmit.
  void record(const Iterate& x) {
    Precoders pc = recover(problem_, x);
    Evaluation e = evaluate(problem_, pc);
    repair_common(problem_, pc, e);
    out_.recovered.push_back(e.objective);
    if (out_.recovered.size() == 1 || e.objective > out_.best_ev.objective) {
      out_.best = std::move(pc);
      out_.best_ev = std::move(e);
      out_.best_residual = rank_residual(x);
    }
  }

  // In the Cholesky form iterates are kept as canonical Cholesky factors, the solver's own
  // variables, so a step's move D = L^{l+1} - L^l (extrapolated below) is a move in one gauge.
  void canonical(Iterate& x) const {
    if (form_ == nlp::BlockForm::kFactor) return;
    for (auto& u : x)
      for (CMat& V : u) V = cholesky_factor(V);
  }

  double penalised(const Evaluation& ev, const Iterate& x) const {
    return ev.objective + mu_ * penalty_sum(x);
  }

  // The common-stream trial (see above): used where `it` lost (most of) a common stream.
  void start_common_trial(const Iterate& trial) {
    for (std::size_t k = 0; k < it_.size(); ++k)
      use_trial_ = use_trial_ || (!np_.served[k].empty() && trial[k][0].squaredNorm() > 1e-10 &&
                                  it_[k][0].squaredNorm() < 0.5 * trial[k][0].squaredNorm());
    if (!use_trial_) return;
    trial_it_ = trial;
    canonical(trial_it_);
    trial_ev_ = evaluate_gains(np_, gains_of_iterate(np_, trial_it_));
  }

  // Revival (`revive` > 0, see S2dcOptions::revive_common_fraction): the first step taken at
  // F = 0 without the common-stream trial is tried once from revived(np, it, revive), kept only
  // if it ends feasible and no worse (as the common-stream trial).
  void maybe_start_revival() {
    if (!(revive_ > 0.0) || use_trial_ || revival_tried_ || !(ev_.objective <= 0.0)) return;
    revival_tried_ = true;
    auto rev = revived(np_, it_, revive_);
    if (!rev) return;
    trial_it_ = std::move(*rev);
    canonical(trial_it_);
    trial_ev_ = evaluate_gains(np_, gains_of_iterate(np_, trial_it_));
    use_trial_ = true;
    reviving_ = true;
  }

  Step drop_trial() {
    use_trial_ = false;
    reviving_ = false;
    return Step::kRedo;
  }

  Step stop_at_deadline() {
    out_.hit_deadline = true;
    out_.trace.stop_reason = "deadline";
    return Step::kStop;
  }

  // The streams whose terms the step's surrogate keeps.
  StepInputs step_inputs(const Iterate& from, const Evaluation& from_ev) const {
    StepInputs in{
        &np_, &from, &from_ev, mu_, {}, {}, form_, o_.total_covariance_blocks, o_.convex_hessian};
    for (std::size_t k = 0; k < it_.size(); ++k) {
      in.common_on.push_back(!np_.served[k].empty() && from[k][0].squaredNorm() > 0.0);
      std::vector<bool> on;
      for (std::size_t j = 0; j < np_.served[k].size(); ++j) {
        const double eve_max = from_ev.max_eve_private_rate(static_cast<int>(k), j);
        // A clipped private term contributes its tight minorant 0, except when F is already 0:
        // then the unclipped rate (a looser minorant) lets the step climb out of the flat
        // region, and the true objective cannot fall below 0.
        on.push_back(
            escape_ || from_ev.objective <= 0.0 ||
            from_ev.gts[static_cast<std::size_t>(np_.served[k][j])].private_rate - eve_max >= 0.0);
      }
      in.priv_on.push_back(std::move(on));
    }
    return in;
  }

  nlp::SolverOptions step_solver_options(const Iterate& from, const Evaluation& from_ev,
                                         bool retrying, bool warm_duals) const {
    nlp::SolverOptions so;
    // Step tolerance: relative to the penalised objective at the step's start (a DC step need
    // not be solved more finely than the outer loop's relative tolerance can see), never below
    // ipopt_tolerance (near F = 0 that floor is what keeps the steps exact).
    so.tol = std::max(o_.ipopt_tolerance,
                      o_.ipopt_relative_tolerance * std::abs(penalised(from_ev, from)));
    so.mu_init = o_.ipopt_mu_init;
    if (warm_duals) {
      so.warm_multipliers = duals_;
      so.mu_init = o_.ipopt_warm_mu_init;
    }
    so.acceptable_tol = std::max(so.tol, 1e-6);
    so.max_iter = retrying     ? o_.cold_retry_iterations
                  : use_trial_ ? std::min(o_.ipopt_max_iterations, o_.trial_max_iterations)
                               : o_.ipopt_max_iterations;
    so.deadline = deadline_;
    return so;
  }

  // Cold retry: a step whose solve started from the previous step's multipliers or stopped at
  // Ipopt's iteration limit, and whose answer was rejected, is solved once more from Ipopt's
  // cold barrier with a larger iteration budget before the start gives up on it (such a step
  // ending a start early was the main way S2DC fell short of the direct NLP).
  struct Retry {
    bool retrying;  // this solve was the retry
    bool warm_duals;
    nlp::SolveStatus status;
  };
  bool retry_cold(const Retry& r) {
    if (r.retrying || o_.cold_retry_iterations <= 0) return false;
    if (!r.warm_duals && r.status != nlp::SolveStatus::kIterationLimit) return false;
    cold_retry_ = true;
    return true;
  }

  // The solver's blocks as the candidate iterate, projected into the budget.
  Iterate candidate(const Iterate& from, const Surrogate& sg, const nlp::SolveResult& res) const {
    Iterate next = from;
    for (std::size_t k = 0; k < it_.size(); ++k) {
      for (std::size_t s = 0; s < sg.block[k].size(); ++s) {
        const int b = sg.block[k][s];
        if (b >= 0) next[k][s] = sg.nlp->block_value(res.x.data(), b);
        // (the cone form's W as its Cholesky factor: the move below is one of factors)
        if (b >= 0 && form_ == nlp::BlockForm::kHermitian) next[k][s] = cholesky_factor(next[k][s]);
      }
      project_power(next[k]);
    }
    return next;
  }

  // Escape step: where a clipped private term ([x]+ at 0) is locally flat, the tight minorant
  // cannot see an improvement. When the tight steps stall, one step uses the unclipped rates
  // (a looser minorant); it is kept only if the true penalised objective does not decrease.
  bool any_clipped() const {
    for (std::size_t k = 0; k < it_.size(); ++k)
      for (std::size_t j = 0; j < np_.served[k].size(); ++j)
        if (ev_.gts[static_cast<std::size_t>(np_.served[k][j])].private_secrecy <= 0.0) return true;
    return false;
  }

  // The relaxed phase (mu = 0) ends when its steps stall (a small gain or a rejected step) with
  // the iterate not yet rank one: from then on the penalty enforces rank one.
  bool end_relaxed_phase(bool rank_ok) {
    if (mu_ != 0.0 || o_.penalty_initial <= 0.0 || rank_ok) return false;
    mu_ = o_.penalty_initial;
    return true;
  }

  // A candidate that lowers the penalised objective or breaks the common-secrecy constraint:
  // drop the trial, try the escape step, end the relaxed phase, retry cold, or stop.
  Step reject(const Retry& retry) {
    ++out_.trace.rejected_steps;
    if (use_trial_) return drop_trial();
    if (!escape_ && any_clipped()) {
      escape_ = true;  // retry this step with the unclipped minorant
      return Step::kUsed;
    }
    if (end_relaxed_phase(rank_residual(it_) <= o_.rank_tolerance)) return Step::kUsed;
    if (retry_cold(retry)) return Step::kUsed;
    out_.trace.stop_reason = "step did not improve the penalised objective";
    out_.converged = true;
    return Step::kStop;
  }

  // Accelerated MM: the DC step moves each factor by D = V^{l+1} - V^l; try V^l + 2 D, then
  // each further trial multiplies the last accepted move by the next t = 4, 8, ..., 64 (so
  // V^l + 8 D, 64 D, 1024 D, ...: a geometric search), while the true penalised objective
  // improves and the common-secrecy constraint holds (factors keep W PSD; power projected).
  // Doubling the move itself (2, 4, 8, ... D) and a 1.5 D trial after a failed 2 D were
  // measured (docs/bench-precode.md): 7-8 % more Ipopt iterations, F within path noise.
  // Returns the penalised objective of the iterate it leaves in `next`.
  double extrapolate(const Iterate& from, Iterate& next, Evaluation& next_ev, double after) const {
    double best_after = after;
    for (double t = 2.0; t <= 64.0; t *= 2.0) {
      Iterate cand = from;
      for (std::size_t k = 0; k < it_.size(); ++k) {
        for (std::size_t s = 0; s < it_[k].size(); ++s)
          cand[k][s] = from[k][s] + t * (next[k][s] - from[k][s]);
        project_power(cand[k]);
      }
      Evaluation cev = evaluate_gains(np_, gains_of_iterate(np_, cand));
      const double j = penalised(cev, cand);
      if (!(j > best_after) || cev.common_violation > 1e-7) break;
      best_after = j;
      next = std::move(cand);
      next_ev = std::move(cev);
    }
    return best_after;
  }

  // An accepted candidate becomes the iterate; the start converges when the gain is small and
  // the iterate rank one (or the penalty at its cap).
  Step accept(const Iterate& from, Iterate next, Evaluation next_ev, double before, double after,
              double surrogate_gain) {
    const bool was_escape = std::exchange(escape_, false);
    use_trial_ = false;
    out_.revived = out_.revived || std::exchange(reviving_, false);
    out_.trace.penalised_after.push_back(after);
    const double best_after = o_.extrapolate ? extrapolate(from, next, next_ev, after) : after;
    // Progress: of the true penalised objective, and of the surrogate (which can climb while the
    // true objective sits on a flat [x]+ at 0).
    const double gain =
        std::max(best_after - before, was_escape || ev_.objective <= 0.0 ? surrogate_gain : 0.0);
    it_ = std::move(next);
    canonical(it_);
    ev_ = std::move(next_ev);
    sanitise_common(np_, it_, ev_);
    out_.trace.objective.push_back(ev_.objective);
    record(it_);
    ++out_.iterations;
    const bool small = gain <= o_.tolerance * std::max(std::abs(before), 1e-3);
    const bool rank_ok = rank_residual(it_) <= o_.rank_tolerance;
    if (small && end_relaxed_phase(rank_ok)) return Step::kUsed;
    if (small && (rank_ok || mu_ >= o_.penalty_max)) {
      if (!was_escape && any_clipped()) {
        escape_ = true;
        return Step::kUsed;
      }
      out_.converged = true;
      out_.trace.stop_reason = rank_ok ? "converged" : "converged (rank-one residual above target)";
      return Step::kStop;
    }
    return Step::kAccepted;
  }

  const Clock::time_point t_start_;
  const PrecodingProblem& problem_;
  const PrecodingProblem& np_;
  const S2dcOptions& o_;
  const std::optional<Clock::time_point> deadline_;
  const double revive_;
  const nlp::BlockForm form_;
  StartOutcome out_;
  Iterate it_;
  Evaluation ev_;
  double mu_;
  // The trial step's start (the common-stream trial or the revival) while one is pending.
  Iterate trial_it_;
  Evaluation trial_ev_;
  bool use_trial_ = false;
  bool revival_tried_ = false;
  bool reviving_ = false;  // the current trial is the revival (not the common-stream trial)
  bool escape_ = false;
  // The previous step's multipliers and the stream flags its surrogate was built with: the next
  // surrogate with the same flags has the same layout, and its solve starts from them.
  std::optional<nlp::Multipliers> duals_;
  std::vector<std::vector<bool>> duals_flags_;
  bool cold_retry_ = false;
};

StartOutcome run_start(const PrecodingProblem& problem, const PrecodingProblem& np, Iterate it,
                       const S2dcOptions& o, std::optional<Clock::time_point> deadline,
                       std::string name, int max_iterations, double mu0,
                       const Iterate* trial = nullptr, double revive = 0.0) {
  return StartRun(problem, np, std::move(it), o, deadline, std::move(name), mu0, trial, revive)
      .run(max_iterations);
}

// ---------------------------------------------------------------------------------------------
// precode's stages. The probe: every start gets a few DC iterations. The finalists: the most
// promising starts continue to the budget. The polish: the exact direct NLP polishes the best
// rank-one answers. The flat-region fallback: the direct NLP from the starts where every answer
// is at F = 0. The starts of a stage are independent and run on the pool (results do not depend
// on the thread count).

// A probe job: a start (repaired), or its copy whose run revives a common stream.
struct ProbeJob {
  std::size_t start;
  Iterate it;    // the repaired start
  bool revived;  // the copy (its run_start gets `revive`)
};

// What one precode call carries from stage to stage.
struct S2dcRun {
  const PrecodingProblem& problem;
  const PrecodingProblem np;  // noise-normalised
  const S2dcOptions& o;
  const std::optional<Clock::time_point> deadline;
  WorkerPool& pool;
  const std::vector<Start> starts;
  std::vector<StartOutcome> outcomes;  // [0, originals): the starts'; then the revived copies
  std::size_t originals = 0;
  bool deadline_hit = false;

  bool any_deadline() const {
    return std::any_of(outcomes.begin(), outcomes.end(),
                       [](const StartOutcome& so) { return so.hit_deadline; });
  }
};

// Every start, then (revive_common_fraction > 0, no deadline) a copy of each start that sits at
// F = 0 with a served UAV's common stream off, whose run revives that stream (see the option).
// With a deadline the copies would take time from the starts themselves.
std::vector<ProbeJob> probe_jobs(S2dcRun& run) {
  const S2dcOptions& o = run.o;
  std::vector<ProbeJob> jobs;
  std::vector<ProbeJob> revived_jobs;
  for (std::size_t i = 0; i < run.starts.size(); ++i) {
    // A start whose common stream breaks Rc_i >= Rc_e has it scaled down until it holds (kept
    // on when possible: a common stream that is off never turns on in the DC iterations).
    Precoders sp = run.starts[i].precoders;
    Evaluation sev = evaluate(run.problem, sp);
    repair_common(run.problem, sp, sev);
    Iterate it = iterate_from(run.problem, sp, run.problem.antennas);
    if (o.revive_common_fraction > 0.0 && !run.deadline) {
      Iterate sane = it;
      Evaluation ev = evaluate_gains(run.np, gains_of_iterate(run.np, sane));
      sanitise_common(run.np, sane, ev);
      if (ev.objective <= 0.0 && revived(run.np, sane, o.revive_common_fraction))
        revived_jobs.push_back({i, it, true});
    }
    jobs.push_back({i, std::move(it), false});
  }
  run.originals = jobs.size();
  for (auto& j : revived_jobs) jobs.push_back(std::move(j));
  return jobs;
}

void probe(S2dcRun& run) {
  const S2dcOptions& o = run.o;
  const int probe_iterations = std::min(o.probe_iterations, o.max_iterations);
  const std::vector<ProbeJob> jobs = probe_jobs(run);
  run.outcomes.resize(jobs.size());
  run.pool.run(static_cast<int>(jobs.size()), [&](int i) {
    const ProbeJob& job = jobs[static_cast<std::size_t>(i)];
    const auto& s = run.starts[job.start];
    const double mu0 = o.relaxed_phase ? 0.0 : o.penalty_initial;
    // The unrepaired start is the common-stream trial of the first step (see StartRun).
    const Iterate trial = iterate_from(run.problem, s.precoders, run.problem.antennas);
    StartOutcome so = run_start(run.problem, run.np, job.it, o, run.deadline,
                                job.revived ? s.name + "_revived" : s.name, probe_iterations, mu0,
                                &trial, job.revived ? o.revive_common_fraction : 0.0);
    // The start itself is a candidate too (the answer is never worse than where it began).
    Evaluation ev0 = evaluate(run.problem, s.precoders);
    if (ev0.objective > so.best_ev.objective && ev0.common_constraint_ok(1e-9)) {
      so.best = s.precoders;
      so.best_ev = std::move(ev0);
      so.best_residual = 0.0;
      so.recovered.push_back(so.best_ev.objective);
    }
    run.outcomes[static_cast<std::size_t>(i)] = std::move(so);
  });
  run.deadline_hit = run.any_deadline();
}

// The outcomes that continue after the probe: the `finalists` most promising starts, then the
// most promising revived copy. Promise is the better of the best rank-one F so far and the SDR
// iterate's F: a start whose streams are still of higher rank (a common stream serving several
// GTs) can climb well above its rank-one recovery.
std::vector<std::size_t> pick_finalists(const S2dcRun& run) {
  const S2dcOptions& o = run.o;
  const auto& outcomes = run.outcomes;
  auto promise = [](const StartOutcome& so) {
    return std::max(so.best_ev.objective,
                    so.trace.objective.empty() ? 0.0 : so.trace.objective.back());
  };
  // The finalists are picked from the starts themselves (revived variants would displace the
  // eventual winner: they climb faster in the probe), then the most promising revived variant
  // joins them.
  auto by_promise = [&](std::size_t from, std::size_t to) {
    std::vector<std::size_t> v;
    for (std::size_t i = from; i < to; ++i) v.push_back(i);
    std::stable_sort(v.begin(), v.end(), [&](std::size_t a, std::size_t b) {
      return promise(outcomes[a]) > promise(outcomes[b]);
    });
    return v;
  };
  // A finalist is a start that can still go on (not converged in the probe, budget left) and
  // whose probe iterate is not another finalist's (two starts that meet in the probe, as SLNR
  // and null-steering beams often do, would take two slots for one path).
  auto can_go_on = [&](std::size_t i) {
    return !outcomes[i].converged && outcomes[i].iterations < o.max_iterations;
  };
  const std::vector<std::size_t> order = by_promise(0, run.originals);
  std::vector<std::size_t> picked;
  for (const std::size_t i : order) {
    if (picked.size() >= static_cast<std::size_t>(o.finalists)) break;
    if (!can_go_on(i)) continue;
    if (std::any_of(picked.begin(), picked.end(), [&](std::size_t f) {
          return same_iterate(outcomes[f].it, outcomes[i].it, kSamePathTolerance);
        }))
      continue;
    picked.push_back(i);
  }
  // One finalist with a common stream: such a start climbs slowly in the probe (its common
  // stream serves several GTs, so its iterate stays of higher rank), and without it the
  // common-stream optima are never reached (population instance 99: the three common-off starts
  // end at 1.48, the direct NLP from the matched filter with a common stream at 4.42).
  auto has_common = [&](std::size_t i) {
    const Iterate& it = outcomes[i].it;
    return std::any_of(it.begin(), it.end(), [](const auto& uav) {
      return !uav.empty() && uav.front().squaredNorm() > 0.0;
    });
  };
  if (o.common_finalist && picked.size() >= 2 &&
      std::none_of(picked.begin(), picked.end(), has_common)) {
    for (const std::size_t i : order) {
      if (can_go_on(i) && has_common(i)) {
        picked.back() = i;
        break;
      }
    }
  }
  std::vector<std::size_t> go_on;
  if (!run.deadline_hit) go_on = picked;
  // Only copies whose revival was accepted: the others ran the start's own path.
  for (const std::size_t r : by_promise(run.originals, outcomes.size())) {
    const StartOutcome& so = outcomes[r];
    if (!so.revived || run.deadline_hit || so.converged || so.iterations >= o.max_iterations)
      continue;
    go_on.push_back(r);
    break;
  }
  return go_on;
}

// Appends a start's continuation `more` to its probe outcome `o`.
void append_continuation(StartOutcome& o, StartOutcome&& more) {
  o.hit_deadline = more.hit_deadline;
  o.revived = o.revived || more.revived;
  o.iterations += more.iterations;
  o.converged = more.converged;
  o.trace.stop_reason = more.trace.stop_reason;
  o.recovered.insert(o.recovered.end(), more.recovered.begin() + 1, more.recovered.end());
  for (std::size_t l = 1; l < more.trace.objective.size(); ++l)
    o.trace.objective.push_back(more.trace.objective[l]);
  auto append = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  append(o.trace.penalised_before, more.trace.penalised_before);
  append(o.trace.penalised_after, more.trace.penalised_after);
  append(o.trace.mu, more.trace.mu);
  append(o.trace.step_ipopt_iterations, more.trace.step_ipopt_iterations);
  append(o.trace.step_status, more.trace.step_status);
  o.trace.rejected_steps += more.trace.rejected_steps;
  o.trace.ipopt_iterations += more.trace.ipopt_iterations;
  o.trace.ms += more.trace.ms;
  if (more.best_ev.objective > o.best_ev.objective) {
    o.best = std::move(more.best);
    o.best_ev = std::move(more.best_ev);
    o.best_residual = more.best_residual;
  }
}

void run_finalists(S2dcRun& run, const std::vector<std::size_t>& go_on) {
  const S2dcOptions& o = run.o;
  run.pool.run(static_cast<int>(go_on.size()), [&](int f) {
    const std::size_t i = go_on[static_cast<std::size_t>(f)];
    StartOutcome& so = run.outcomes[i];
    const int remaining = o.max_iterations - so.iterations;
    // so.mu is already the weight of the next step (the run grows it after every step).
    StartOutcome more =
        run_start(run.problem, run.np, so.it, o, run.deadline, so.trace.start, remaining, so.mu,
                  nullptr, i >= run.originals ? o.revive_common_fraction : 0.0);
    append_continuation(so, std::move(more));
  });
  run.deadline_hit = run.deadline_hit || run.any_deadline();
}

// Outcomes by their best F (ties: the earlier start).
std::vector<std::size_t> rank_outcomes(const S2dcRun& run) {
  std::vector<std::size_t> ranked(run.outcomes.size());
  for (std::size_t i = 0; i < ranked.size(); ++i) ranked[i] = i;
  std::stable_sort(ranked.begin(), ranked.end(), [&](std::size_t a, std::size_t b) {
    return run.outcomes[a].best_ev.objective > run.outcomes[b].best_ev.objective;
  });
  return ranked;
}

struct Polish {
  std::vector<std::size_t> candidates;  // the outcomes polished, the starts' first
  std::size_t originals = 0;            // candidates[0, originals) are starts
  std::vector<Refined> polished;        // one per candidate; empty when the polish did not run
  std::size_t chosen = 0;               // the best polished answer (index into candidates)
};

// The `polish_candidates` best answers of the starts, repeats of an answer dropped; the best
// copy whose revival was accepted (a finalist or not) is polished as one more when it ends above
// the last of them (so the revival never takes a polish away from a start).
Polish polish_candidates(const S2dcRun& run, const std::vector<std::size_t>& ranked) {
  Polish pl;
  auto add_candidate = [&](std::size_t i) {
    const bool repeat = std::any_of(pl.candidates.begin(), pl.candidates.end(), [&](std::size_t c) {
      return same_beams(run.outcomes[c].best, run.outcomes[i].best, 1e-6);
    });
    if (!repeat) pl.candidates.push_back(i);
  };
  for (const std::size_t i : ranked) {
    if (pl.candidates.size() >= static_cast<std::size_t>(run.o.polish_candidates)) break;
    if (i < run.originals) add_candidate(i);
  }
  pl.originals = pl.candidates.size();
  for (const std::size_t i : ranked) {
    if (i < run.originals || !run.outcomes[i].revived) continue;
    if (!pl.candidates.empty() &&
        run.outcomes[i].best_ev.objective > run.outcomes[pl.candidates.back()].best_ev.objective)
      add_candidate(i);
    break;
  }
  return pl;
}

// The direct NLP polishes every candidate (on the pool, so the second costs no wall time on two
// threads); the best polished answer is chosen.
void run_polish(S2dcRun& run, Polish& pl, S2dcDiagnostics* diagnostics) {
  const S2dcOptions& o = run.o;
  nlp::SolverOptions so;
  so.tol = 1e-7;
  so.acceptable_tol = 1e-5;
  so.max_iter = o.polish_max_iterations;
  so.deadline = run.deadline;
  so.warm_start = o.polish_warm_start;
  if (o.polish_warm_start) so.mu_init = o.polish_mu_init;
  const auto t_polish = Clock::now();
  pl.polished.resize(pl.candidates.size());
  run.pool.run(static_cast<int>(pl.candidates.size()), [&](int c) {
    Refined& r = pl.polished[static_cast<std::size_t>(c)];
    const StartOutcome& from = run.outcomes[pl.candidates[static_cast<std::size_t>(c)]];
    r.pc = from.best;
    r.ev = from.best_ev;
    r.rr = refine_direct(run.problem, run.np, r.pc, r.ev, so, o.total_covariance_blocks);
  });
  for (std::size_t c = 1; c < pl.polished.size(); ++c)
    if (pl.polished[c].ev.objective > pl.polished[pl.chosen].ev.objective) pl.chosen = c;
  if (diagnostics) {
    for (const auto& r : pl.polished) diagnostics->polish_ipopt_iterations += r.rr.iterations;
    diagnostics->polish_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - t_polish).count();
    diagnostics->polish_improved = pl.polished[pl.chosen].rr.improved;
  }
  for (const auto& r : pl.polished)
    run.deadline_hit = run.deadline_hit || r.rr.status == nlp::SolveStatus::kTimeLimit;
}

struct Fallback {
  std::vector<Refined> flat;  // the direct NLP from every start; empty when it did not run
  std::size_t best = 0;       // index into flat of the answer; flat.size() or more: none better
};

// Flat-region fallback: where every answer ends at F = 0 (each DC path stuck where its rates
// are stationary, e.g. a UAV whose GTs cannot out-rate its Eves with its common stream off),
// the direct NLP is also run from the starts themselves, from Ipopt's cold barrier (the
// starts are far from any answer); the best F is kept. It is decided on the starts' own
// answers (what the call returns with the revival off), so a copy that ends barely above 0
// cannot take the fallback away.
Fallback flat_fallback(S2dcRun& run, const Polish& pl, std::size_t best,
                       S2dcDiagnostics* diagnostics) {
  const S2dcOptions& o = run.o;
  const bool improved = !pl.polished.empty() && pl.polished[pl.chosen].rr.improved;
  const double answer_f =
      improved ? pl.polished[pl.chosen].ev.objective : run.outcomes[best].best_ev.objective;
  double originals_f = 0.0;
  if (pl.polished.empty()) {
    for (std::size_t i = 0; i < run.originals; ++i)
      originals_f = std::max(originals_f, run.outcomes[i].best_ev.objective);
  } else {
    for (std::size_t c = 0; c < pl.originals; ++c)
      originals_f = std::max(originals_f, pl.polished[c].ev.objective);
  }
  Fallback fb;
  fb.best = run.starts.size();
  if (!o.flat_fallback || run.deadline_hit || !(originals_f <= 0.0)) return fb;
  nlp::SolverOptions so;
  so.tol = 1e-7;
  so.acceptable_tol = 1e-5;
  so.max_iter = o.flat_fallback_iterations;
  so.deadline = run.deadline;
  so.warm_start = false;
  fb.flat = refine_starts(run.problem, run.np, run.starts, so, run.pool, o.total_covariance_blocks);
  double f = answer_f;
  for (std::size_t i = 0; i < fb.flat.size(); ++i) {
    run.deadline_hit = run.deadline_hit || fb.flat[i].rr.status == nlp::SolveStatus::kTimeLimit;
    if (diagnostics) diagnostics->fallback_ipopt_iterations += fb.flat[i].rr.iterations;
    if (fb.flat[i].ev.objective > f && fb.flat[i].ev.common_constraint_ok(1e-9)) {
      f = fb.flat[i].ev.objective;
      fb.best = i;
    }
  }
  return fb;
}

// The answer: the chosen start's best rank-one iterate, replaced by its polish when that
// improved it and by the fallback's when that reached F > 0.
void write_report(PrecodeReport& r, S2dcRun& run, std::size_t best, Polish& pl, Fallback& fb,
                  S2dcDiagnostics* diagnostics) {
  StartOutcome& o = run.outcomes[best];
  r.precoders = o.best;
  r.evaluation = o.best_ev;
  r.rank_one_residual = o.best_residual;
  r.iterations = o.iterations;
  r.trace = o.recovered;
  r.status = o.converged ? PrecodeStatus::kConverged : PrecodeStatus::kMaxIterations;
  r.message = "start " + o.trace.start + ": " + o.trace.stop_reason;
  if (!pl.polished.empty() && pl.polished[pl.chosen].rr.improved) {
    r.precoders = std::move(pl.polished[pl.chosen].pc);
    r.evaluation = std::move(pl.polished[pl.chosen].ev);
    r.trace.push_back(r.evaluation.objective);
    r.rank_one_residual = 0.0;
    r.message += "; polished by the direct NLP";
  }
  const bool fell_back = fb.best < fb.flat.size();
  if (fell_back) {
    r.precoders = std::move(fb.flat[fb.best].pc);
    r.evaluation = std::move(fb.flat[fb.best].ev);
    r.trace.push_back(r.evaluation.objective);
    r.rank_one_residual = 0.0;
    r.message = "every answer at F = 0; the direct NLP from start " + run.starts[fb.best].name +
                " reached F > 0";
    // The answer is the NLP's: its solve's outcome is the status.
    const nlp::SolveStatus st = fb.flat[fb.best].rr.status;
    r.status = st == nlp::SolveStatus::kOptimal || st == nlp::SolveStatus::kAcceptable
                   ? PrecodeStatus::kConverged
                   : PrecodeStatus::kMaxIterations;
  }
  for (auto& out : run.outcomes) {
    out.trace.final_objective = out.best_ev.objective;
    if (diagnostics) diagnostics->starts.push_back(out.trace);
  }
  if (diagnostics)
    diagnostics->chosen_start = fell_back ? run.starts[fb.best].name + "_fallback" : o.trace.start;
  if (run.deadline_hit) {
    r.status = PrecodeStatus::kDeadline;
    r.message += " (deadline reached: best feasible iterate so far)";
  }
}

}  // namespace

void S2dcOptions::validate() const {
  if (max_iterations < 1 || max_iterations > 10000)
    throw std::invalid_argument("max_iterations must be in 1..10000");
  if (!(tolerance > 0.0 && tolerance < 1.0))
    throw std::invalid_argument("tolerance must be in (0, 1)");
  if (!(penalty_initial >= 0.0 && std::isfinite(penalty_initial)))
    throw std::invalid_argument("penalty_initial must be finite and >= 0");
  if (!(penalty_growth >= 1.0 && std::isfinite(penalty_growth)))
    throw std::invalid_argument("penalty_growth must be finite and >= 1");
  if (!(penalty_max >= penalty_initial && std::isfinite(penalty_max)))
    throw std::invalid_argument("penalty_max must be finite and >= penalty_initial");
  if (!(rank_tolerance > 0.0)) throw std::invalid_argument("rank_tolerance must be > 0");
  if (deadline_ms && !(std::isfinite(*deadline_ms) && *deadline_ms > 0.0))
    throw std::invalid_argument("deadline_ms must be finite and > 0");
  if (!(mrt_common_fraction >= 0.0 && mrt_common_fraction < 1.0))
    throw std::invalid_argument("mrt_common_fraction must be in [0, 1)");
  if (probe_iterations < 1) throw std::invalid_argument("probe_iterations must be >= 1");
  if (finalists < 1) throw std::invalid_argument("finalists must be >= 1");
  if (threads < 1 || threads > 64) throw std::invalid_argument("threads must be in 1..64");
  if (polish_max_iterations < 1) throw std::invalid_argument("polish_max_iterations must be >= 1");
  if (polish_candidates < 1 || polish_candidates > 16)
    throw std::invalid_argument("polish_candidates must be in 1..16");
  if (!(polish_mu_init > 0.0 && std::isfinite(polish_mu_init)))
    throw std::invalid_argument("polish_mu_init must be finite and > 0");
  if (ipopt_max_iterations < 1) throw std::invalid_argument("ipopt_max_iterations must be >= 1");
  if (trial_max_iterations < 1) throw std::invalid_argument("trial_max_iterations must be >= 1");
  if (!(ipopt_tolerance > 0.0)) throw std::invalid_argument("ipopt_tolerance must be > 0");
  if (!(ipopt_relative_tolerance >= 0.0 && ipopt_relative_tolerance < 1.0))
    throw std::invalid_argument("ipopt_relative_tolerance must be in [0, 1)");
  if (!(ipopt_mu_init > 0.0)) throw std::invalid_argument("ipopt_mu_init must be > 0");
  if (!(ipopt_warm_mu_init > 0.0)) throw std::invalid_argument("ipopt_warm_mu_init must be > 0");
  if (cold_retry_iterations < 0 || cold_retry_iterations > 10000)
    throw std::invalid_argument("cold_retry_iterations must be in 0..10000");
  if (flat_fallback_iterations < 1)
    throw std::invalid_argument("flat_fallback_iterations must be >= 1");
  if (!(revive_common_fraction >= 0.0 && revive_common_fraction < 1.0))
    throw std::invalid_argument("revive_common_fraction must be in [0, 1)");
}

Precoders slnr_beams(const PrecodingProblem& problem) {
  Precoders out = zero_precoders(problem);
  for (std::size_t k = 0; k < out.size(); ++k) {
    const auto& served = problem.served[k];
    if (served.empty()) continue;
    const double P = problem.max_power_w[k];
    const CMat leak = eve_gram(problem, static_cast<int>(k), problem.noise_w / P);
    for (std::size_t j = 0; j < served.size(); ++j) {
      CMat B = leak;
      for (std::size_t jj = 0; jj < served.size(); ++jj)
        if (jj != j) {
          const CVec& h = problem.channels.gt[k][static_cast<std::size_t>(served[jj])];
          B += h * h.adjoint();
        }
      const CVec& h = problem.channels.gt[k][static_cast<std::size_t>(served[j])];
      // The numerator h h^H has rank one: the generalised eigenvector is B^{-1} h.
      CVec v = B.ldlt().solve(h);
      const double n = v.norm();
      if (!(n > 0.0) || !v.allFinite()) continue;
      out[k].priv[j] = std::sqrt(P / static_cast<double>(served.size())) * (v / n);
    }
  }
  return out;
}

S2dcPrecoder::S2dcPrecoder(S2dcOptions options) : options_(options) { options_.validate(); }

PrecodeReport S2dcPrecoder::precode(const PrecodingProblem& problem, const Precoders* warm_start) {
  return precode(problem, warm_start, nullptr);
}

PrecodeReport S2dcPrecoder::precode(const PrecodingProblem& problem, const Precoders* warm_start,
                                    S2dcDiagnostics* diagnostics) {
  const auto t0 = Clock::now();
  problem.validate();
  if (warm_start) check_shapes(problem, *warm_start);
  const auto deadline = deadline_after(t0, options_.deadline_ms);
  PrecodeReport r;
  r.method = "s2dc";
  if (problem.served_count() == 0) {
    r = no_served_report(problem, r.method);
  } else {
    S2dcRun run{problem,
                normalise(problem),
                options_,
                deadline,
                start_pool(options_.threads),
                standard_starts(problem, warm_start, options_.use_slnr_start,
                                options_.use_mrt_starts, options_.mrt_common_fraction),
                {},
                0,
                false};
    probe(run);
    run_finalists(run, pick_finalists(run));
    const std::vector<std::size_t> ranked = rank_outcomes(run);
    Polish pl = polish_candidates(run, ranked);
    if (options_.polish && !run.deadline_hit) run_polish(run, pl, diagnostics);
    const std::size_t best = pl.polished.empty() ? ranked.front() : pl.candidates[pl.chosen];
    Fallback fb = flat_fallback(run, pl, best, diagnostics);
    write_report(r, run, best, pl, fb, diagnostics);
  }
  r.solve_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return r;
}

}  // namespace hetuav

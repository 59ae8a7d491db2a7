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

  // Objective: minimise -phi + mu * sum_W tr(W (I - v v^H)), v the iterate's principal
  // eigenvector (any unit vector for a zero matrix: the served GT's channel direction).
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

// `trial`, when given, is the start before its common streams were repaired or switched off
// (a common stream whose secrecy is negative breaks Rc_i >= Rc_e): the first step is solved
// from it, its common rows infeasible at the start (Ipopt starts infeasible), and kept only if
// it ends feasible and at least as good as `it`. Otherwise the
// iterations go on from `it`. This lets a common stream turn toward a direction where it has
// positive secrecy instead of being lost at the start (it never turns on again).
StartOutcome run_start(const PrecodingProblem& problem, const PrecodingProblem& np, Iterate it,
                       const S2dcOptions& o, std::optional<Clock::time_point> deadline,
                       std::string name, int max_iterations, double mu0,
                       const Iterate* trial = nullptr, double revive = 0.0) {
  const auto t_start = Clock::now();
  const nlp::BlockForm form = block_form(o.psd_form, np.antennas);
  const bool cholesky = form != nlp::BlockForm::kFactor;
  // In the Cholesky form iterates are kept as canonical Cholesky factors, the solver's own
  // variables, so a step's move D = L^{l+1} - L^l (extrapolated below) is a move in one gauge.
  auto canonical = [&](Iterate& x) {
    if (!cholesky) return;
    for (auto& u : x)
      for (CMat& V : u) V = cholesky_factor(V);
  };
  canonical(it);
  StartOutcome out;
  out.trace.start = std::move(name);
  // Rank-one recovery of an accepted iterate: the precoders one would transmit.
  auto record = [&](const Iterate& x) {
    Precoders pc = recover(problem, x);
    Evaluation e = evaluate(problem, pc);
    repair_common(problem, pc, e);
    out.recovered.push_back(e.objective);
    if (out.recovered.size() == 1 || e.objective > out.best_ev.objective) {
      out.best = std::move(pc);
      out.best_ev = std::move(e);
      out.best_residual = rank_residual(x);
    }
  };
  Evaluation ev = evaluate_gains(np, gains_of_iterate(np, it));
  sanitise_common(np, it, ev);
  out.trace.objective.push_back(ev.objective);
  record(it);
  double mu = mu0;
  // The common-stream trial (see above): used where `it` lost (most of) a common stream.
  Iterate trial_it;
  Evaluation trial_ev;
  bool use_trial = false;
  // Revival (`revive` > 0, see S2dcOptions::revive_common_fraction): the first step taken at
  // F = 0 without the common-stream trial is tried once from revived(np, it, revive), kept only
  // if it ends feasible and no worse (as the common-stream trial).
  bool revival_tried = false;
  bool reviving = false;  // the current trial is the revival (not the common-stream trial)
  if (trial) {
    for (std::size_t k = 0; k < it.size(); ++k)
      use_trial = use_trial || (!np.served[k].empty() && (*trial)[k][0].squaredNorm() > 1e-10 &&
                                it[k][0].squaredNorm() < 0.5 * (*trial)[k][0].squaredNorm());
    if (use_trial) {
      trial_it = *trial;
      canonical(trial_it);
      trial_ev = evaluate_gains(np, gains_of_iterate(np, trial_it));
    }
  }
  // The relaxed phase (mu = 0) ends when its steps stall (a small gain or a rejected step) with
  // the iterate not yet rank one: from then on the penalty enforces rank one.
  auto end_relaxed_phase = [&](bool rank_ok) {
    if (mu != 0.0 || o.penalty_initial <= 0.0 || rank_ok) return false;
    mu = o.penalty_initial;
    return true;
  };
  // Escape step: where a clipped private term ([x]+ at 0) is locally flat, the tight minorant
  // cannot see an improvement. When the tight steps stall, one step uses the unclipped rates
  // (a looser minorant); it is kept only if the true penalised objective does not decrease.
  bool escape = false;
  auto any_clipped = [&]() {
    for (std::size_t k = 0; k < it.size(); ++k)
      for (std::size_t j = 0; j < np.served[k].size(); ++j)
        if (ev.gts[static_cast<std::size_t>(np.served[k][j])].private_secrecy <= 0.0) return true;
    return false;
  };
  // The previous step's multipliers and the stream flags its surrogate was built with: the next
  // surrogate with the same flags has the same layout, and its solve starts from them.
  std::optional<nlp::Multipliers> duals;
  std::vector<std::vector<bool>> duals_flags;
  // Cold retry: a step whose solve started from the previous step's multipliers or stopped at
  // Ipopt's iteration limit, and whose answer was rejected, is solved once more from Ipopt's
  // cold barrier with a larger iteration budget before the start gives up on it (such a step
  // ending a start early was the main way S2DC fell short of the direct NLP).
  bool cold_retry = false;
  for (int l = 0; l < max_iterations; ++l) {
    if (deadline && Clock::now() >= *deadline) {
      out.hit_deadline = true;
      out.trace.stop_reason = "deadline";
      break;
    }
    if (revive > 0.0 && !use_trial && !revival_tried && ev.objective <= 0.0) {
      revival_tried = true;
      if (auto rev = revived(np, it, revive)) {
        trial_it = std::move(*rev);
        canonical(trial_it);
        trial_ev = evaluate_gains(np, gains_of_iterate(np, trial_it));
        use_trial = true;
        reviving = true;
      }
    }
    const Iterate& from = use_trial ? trial_it : it;
    const Evaluation& from_ev = use_trial ? trial_ev : ev;
    // A failed trial is retried from `it` without using up a step.
    auto drop_trial = [&]() {
      use_trial = false;
      reviving = false;
      --l;
    };
    StepInputs in{
        &np, &from, &from_ev, mu, {}, {}, form, o.total_covariance_blocks, o.convex_hessian};
    for (std::size_t k = 0; k < it.size(); ++k) {
      in.common_on.push_back(!np.served[k].empty() && from[k][0].squaredNorm() > 0.0);
      std::vector<bool> on;
      for (std::size_t j = 0; j < np.served[k].size(); ++j) {
        const double eve_max = from_ev.max_eve_private_rate(static_cast<int>(k), j);
        // A clipped private term contributes its tight minorant 0, except when F is already 0:
        // then the unclipped rate (a looser minorant) lets the step climb out of the flat
        // region, and the true objective cannot fall below 0.
        on.push_back(
            escape || from_ev.objective <= 0.0 ||
            from_ev.gts[static_cast<std::size_t>(np.served[k][j])].private_rate - eve_max >= 0.0);
      }
      in.priv_on.push_back(std::move(on));
    }
    std::vector<std::vector<bool>> flags = in.priv_on;
    flags.push_back(in.common_on);
    Surrogate sg = build_surrogate(in);
    nlp::SolverOptions so;
    // Step tolerance: relative to the penalised objective at the step's start (a DC step need
    // not be solved more finely than the outer loop's relative tolerance can see), never below
    // ipopt_tolerance (near F = 0 that floor is what keeps the steps exact).
    so.tol = std::max(o.ipopt_tolerance, o.ipopt_relative_tolerance *
                                             std::abs(from_ev.objective + mu * penalty_sum(from)));
    so.mu_init = o.ipopt_mu_init;
    // This solve is the cold retry of the previous attempt (one retry per step).
    const bool retrying = std::exchange(cold_retry, false);
    const bool warm_duals = o.ipopt_warm_duals && duals && flags == duals_flags && !retrying;
    if (warm_duals) {
      so.warm_multipliers = duals;
      so.mu_init = o.ipopt_warm_mu_init;
    }
    so.acceptable_tol = std::max(so.tol, 1e-6);
    so.max_iter = retrying    ? o.cold_retry_iterations
                  : use_trial ? std::min(o.ipopt_max_iterations, o.trial_max_iterations)
                              : o.ipopt_max_iterations;
    // Whether a rejected or failed answer of this solve earns a cold retry.
    auto retry_cold = [&](nlp::SolveStatus st) {
      if (retrying || o.cold_retry_iterations <= 0) return false;
      if (!warm_duals && st != nlp::SolveStatus::kIterationLimit) return false;
      cold_retry = true;
      return true;
    };
    so.deadline = deadline;
    std::vector<double> x0(static_cast<std::size_t>(sg.nlp->n()));
    sg.nlp->start(x0.data());
    const double surrogate_start = sg.nlp->f(x0.data());
    const nlp::SolveResult res = nlp::solve(*sg.nlp, so);
    out.trace.ipopt_iterations += res.iterations;
    if (!res.x.empty()) {
      duals = res.multipliers;
      duals_flags = std::move(flags);
    }
    out.trace.step_ipopt_iterations.push_back(res.iterations);
    out.trace.step_status.push_back(nlp::to_string(res.status));
    if (res.status == nlp::SolveStatus::kTimeLimit) {
      out.hit_deadline = true;
      out.trace.stop_reason = "deadline";
      break;
    }
    if (res.x.empty()) {
      if (use_trial) {
        drop_trial();
        continue;
      }
      if (retry_cold(res.status)) continue;
      out.trace.stop_reason = std::string("solver failed: ") + nlp::to_string(res.status);
      break;
    }
    // Candidate iterate: the solver's blocks, projected into the budget.
    Iterate next = from;
    for (std::size_t k = 0; k < it.size(); ++k) {
      for (std::size_t s = 0; s < sg.block[k].size(); ++s) {
        const int b = sg.block[k][s];
        if (b >= 0) next[k][s] = sg.nlp->block_value(res.x.data(), b);
        // (the cone form's W as its Cholesky factor: the move below is one of factors)
        if (b >= 0 && form == nlp::BlockForm::kHermitian) next[k][s] = cholesky_factor(next[k][s]);
      }
      project_power(next[k]);
    }
    Evaluation next_ev = evaluate_gains(np, gains_of_iterate(np, next));
    const double before = ev.objective + mu * penalty_sum(it);
    const double after = next_ev.objective + mu * penalty_sum(next);
    out.trace.mu.push_back(mu);
    out.trace.penalised_before.push_back(before);
    const double slack = 1e-7 * std::max(1.0, std::abs(before));
    if (!(after >= before - slack) || next_ev.common_violation > 1e-7) {
      ++out.trace.rejected_steps;
      out.trace.penalised_after.push_back(after);
      if (use_trial) {
        drop_trial();
        continue;
      }
      if (!escape && any_clipped()) {
        escape = true;  // retry this step with the unclipped minorant
        continue;
      }
      if (end_relaxed_phase(rank_residual(it) <= o.rank_tolerance)) continue;
      if (retry_cold(res.status)) continue;
      out.trace.stop_reason = "step did not improve the penalised objective";
      out.converged = true;
      break;
    }
    const bool was_escape = escape;
    escape = false;
    use_trial = false;
    out.revived = out.revived || std::exchange(reviving, false);
    out.trace.penalised_after.push_back(after);
    double best_after = after;
    if (o.extrapolate) {
      // Accelerated MM: the DC step moves each factor by D = V^{l+1} - V^l; try V^l + 2 D, then
      // each further trial multiplies the last accepted move by the next t = 4, 8, ..., 64 (so
      // V^l + 8 D, 64 D, 1024 D, ...: a geometric search), while the true penalised objective
      // improves and the common-secrecy constraint holds (factors keep W PSD; power projected).
      // Doubling the move itself (2, 4, 8, ... D) and a 1.5 D trial after a failed 2 D were
      // measured (docs/bench-precode.md): 7-8 % more Ipopt iterations, F within path noise.
      for (double t = 2.0; t <= 64.0; t *= 2.0) {
        Iterate cand = from;
        for (std::size_t k = 0; k < it.size(); ++k) {
          for (std::size_t s = 0; s < it[k].size(); ++s)
            cand[k][s] = from[k][s] + t * (next[k][s] - from[k][s]);
          project_power(cand[k]);
        }
        Evaluation cev = evaluate_gains(np, gains_of_iterate(np, cand));
        const double j = cev.objective + mu * penalty_sum(cand);
        if (!(j > best_after) || cev.common_violation > 1e-7) break;
        best_after = j;
        next = std::move(cand);
        next_ev = std::move(cev);
      }
    }
    // Progress: of the true penalised objective, and of the surrogate (which can climb while the
    // true objective sits on a flat [x]+ at 0).
    const double surrogate_gain = res.x.empty() ? 0.0 : surrogate_start - res.objective;
    const double gain =
        std::max(best_after - before, was_escape || ev.objective <= 0.0 ? surrogate_gain : 0.0);
    it = std::move(next);
    canonical(it);
    ev = std::move(next_ev);
    sanitise_common(np, it, ev);
    out.trace.objective.push_back(ev.objective);
    record(it);
    ++out.iterations;
    const bool small = gain <= o.tolerance * std::max(std::abs(before), 1e-3);
    const bool rank_ok = rank_residual(it) <= o.rank_tolerance;
    if (small && end_relaxed_phase(rank_ok)) continue;
    if (small && (rank_ok || mu >= o.penalty_max)) {
      if (!was_escape && any_clipped()) {
        escape = true;
        continue;
      }
      out.converged = true;
      out.trace.stop_reason = rank_ok ? "converged" : "converged (rank-one residual above target)";
      break;
    }
    mu = std::min(mu * o.penalty_growth, o.penalty_max);
  }
  if (out.trace.stop_reason.empty()) out.trace.stop_reason = "max_iterations";
  out.trace.ms = std::chrono::duration<double, std::milli>(Clock::now() - t_start).count();
  out.it = std::move(it);
  out.mu = mu;
  return out;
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
  auto finish = [&]() {
    r.solve_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    return r;
  };
  if (problem.served_count() == 0) {
    r = no_served_report(problem, r.method);
    return finish();
  }

  const PrecodingProblem np = normalise(problem);
  const std::vector<Start> starts =
      standard_starts(problem, warm_start, options_.use_slnr_start, options_.use_mrt_starts,
                      options_.mrt_common_fraction);

  // Stage 1: every start gets a few DC iterations; stage 2: the most promising continue to the
  // budget; stage 3: the exact direct NLP polishes the best rank-one answer. The starts of a
  // stage are independent and run on `threads` threads (results do not depend on the count).
  WorkerPool& pool = start_pool(options_.threads);
  const int probe = std::min(options_.probe_iterations, options_.max_iterations);
  // Probe jobs: every start, then (revive_common_fraction > 0, no deadline) a copy of each start
  // that sits at F = 0 with a served UAV's common stream off, whose run revives that stream (see
  // the option). With a deadline the copies would take time from the starts themselves.
  struct ProbeJob {
    std::size_t start;
    Iterate it;    // the repaired start
    bool revived;  // the copy (its run_start gets `revive`)
  };
  std::vector<ProbeJob> jobs;
  std::vector<ProbeJob> revived_jobs;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    // A start whose common stream breaks Rc_i >= Rc_e has it scaled down until it holds (kept
    // on when possible: a common stream that is off never turns on in the DC iterations).
    Precoders sp = starts[i].precoders;
    Evaluation sev = evaluate(problem, sp);
    repair_common(problem, sp, sev);
    Iterate it = iterate_from(problem, sp, problem.antennas);
    if (options_.revive_common_fraction > 0.0 && !deadline) {
      Iterate sane = it;
      Evaluation ev = evaluate_gains(np, gains_of_iterate(np, sane));
      sanitise_common(np, sane, ev);
      if (ev.objective <= 0.0 && revived(np, sane, options_.revive_common_fraction))
        revived_jobs.push_back({i, it, true});
    }
    jobs.push_back({i, std::move(it), false});
  }
  const std::size_t originals = jobs.size();
  for (auto& j : revived_jobs) jobs.push_back(std::move(j));
  std::vector<StartOutcome> outcomes(jobs.size());
  pool.run(static_cast<int>(jobs.size()), [&](int i) {
    const ProbeJob& job = jobs[static_cast<std::size_t>(i)];
    const auto& s = starts[job.start];
    const double mu0 = options_.relaxed_phase ? 0.0 : options_.penalty_initial;
    // The unrepaired start is the common-stream trial of the first step (see run_start).
    const Iterate trial = iterate_from(problem, s.precoders, problem.antennas);
    StartOutcome o = run_start(problem, np, job.it, options_, deadline,
                               job.revived ? s.name + "_revived" : s.name, probe, mu0, &trial,
                               job.revived ? options_.revive_common_fraction : 0.0);
    // The start itself is a candidate too (the answer is never worse than where it began).
    Evaluation ev0 = evaluate(problem, s.precoders);
    if (ev0.objective > o.best_ev.objective && ev0.common_constraint_ok(1e-9)) {
      o.best = s.precoders;
      o.best_ev = std::move(ev0);
      o.best_residual = 0.0;
      o.recovered.push_back(o.best_ev.objective);
    }
    outcomes[static_cast<std::size_t>(i)] = std::move(o);
  });
  auto any_deadline = [&]() {
    return std::any_of(outcomes.begin(), outcomes.end(),
                       [](const StartOutcome& so) { return so.hit_deadline; });
  };
  bool deadline_hit = any_deadline();
  // Stage 2: the `finalists` most promising starts continue. Promise is the better of the best
  // rank-one F so far and the SDR iterate's F: a start whose streams are still of higher rank
  // (a common stream serving several GTs) can climb well above its rank-one recovery.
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
    const StartOutcome& o = outcomes[i];
    return !o.converged && o.iterations < options_.max_iterations;
  };
  const std::vector<std::size_t> order = by_promise(0, originals);
  std::vector<std::size_t> picked;
  for (const std::size_t i : order) {
    if (picked.size() >= static_cast<std::size_t>(options_.finalists)) break;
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
  if (options_.common_finalist && picked.size() >= 2 &&
      std::none_of(picked.begin(), picked.end(), has_common)) {
    for (const std::size_t i : order) {
      if (can_go_on(i) && has_common(i)) {
        picked.back() = i;
        break;
      }
    }
  }
  std::vector<std::size_t> go_on;
  if (!deadline_hit) go_on = picked;
  // Only copies whose revival was accepted: the others ran the start's own path.
  for (const std::size_t r : by_promise(originals, outcomes.size())) {
    const StartOutcome& o = outcomes[r];
    if (!o.revived || deadline_hit || o.converged || o.iterations >= options_.max_iterations)
      continue;
    go_on.push_back(r);
    break;
  }
  pool.run(static_cast<int>(go_on.size()), [&](int f) {
    StartOutcome& o = outcomes[go_on[static_cast<std::size_t>(f)]];
    const int remaining = options_.max_iterations - o.iterations;
    // o.mu is already the weight of the next step (run_start grows it after every step).
    StartOutcome more = run_start(
        problem, np, o.it, options_, deadline, o.trace.start, remaining, o.mu, nullptr,
        go_on[static_cast<std::size_t>(f)] >= originals ? options_.revive_common_fraction : 0.0);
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
  });
  deadline_hit = deadline_hit || any_deadline();
  // Outcomes by their best F (ties: the earlier start), repeats of an answer dropped.
  std::vector<std::size_t> ranked(outcomes.size());
  for (std::size_t i = 0; i < ranked.size(); ++i) ranked[i] = i;
  std::stable_sort(ranked.begin(), ranked.end(), [&](std::size_t a, std::size_t b) {
    return outcomes[a].best_ev.objective > outcomes[b].best_ev.objective;
  });
  std::size_t best = ranked.front();
  // Stage 3: the direct NLP polishes the `polish_candidates` best answers (on the pool, so the
  // second costs no wall time on two threads); the best polished answer wins.
  // The candidates come from the starts themselves; the best copy whose revival was accepted (a
  // finalist or not) is polished as one more when it ends above the last of them (so the revival
  // never takes a polish away from a start).
  std::vector<std::size_t> candidates;
  auto add_candidate = [&](std::size_t i) {
    const bool repeat = std::any_of(candidates.begin(), candidates.end(), [&](std::size_t c) {
      return same_beams(outcomes[c].best, outcomes[i].best, 1e-6);
    });
    if (!repeat) candidates.push_back(i);
  };
  for (const std::size_t i : ranked) {
    if (candidates.size() >= static_cast<std::size_t>(options_.polish_candidates)) break;
    if (i < originals) add_candidate(i);
  }
  const std::size_t polished_originals = candidates.size();
  for (const std::size_t i : ranked) {
    if (i < originals || !outcomes[i].revived) continue;
    if (!candidates.empty() &&
        outcomes[i].best_ev.objective > outcomes[candidates.back()].best_ev.objective)
      add_candidate(i);
    break;
  }
  std::vector<Refined> polished;
  std::size_t chosen = 0;  // index into candidates / polished
  if (options_.polish && !deadline_hit) {
    nlp::SolverOptions so;
    so.tol = 1e-7;
    so.acceptable_tol = 1e-5;
    so.max_iter = options_.polish_max_iterations;
    so.deadline = deadline;
    so.warm_start = options_.polish_warm_start;
    if (options_.polish_warm_start) so.mu_init = options_.polish_mu_init;
    const auto t_polish = Clock::now();
    polished.resize(candidates.size());
    pool.run(static_cast<int>(candidates.size()), [&](int c) {
      Refined& pl = polished[static_cast<std::size_t>(c)];
      const StartOutcome& from = outcomes[candidates[static_cast<std::size_t>(c)]];
      pl.pc = from.best;
      pl.ev = from.best_ev;
      pl.rr = refine_direct(problem, np, pl.pc, pl.ev, so, options_.total_covariance_blocks);
    });
    for (std::size_t c = 1; c < polished.size(); ++c)
      if (polished[c].ev.objective > polished[chosen].ev.objective) chosen = c;
    best = candidates[chosen];
    if (diagnostics) {
      for (const auto& pl : polished) diagnostics->polish_ipopt_iterations += pl.rr.iterations;
      diagnostics->polish_ms =
          std::chrono::duration<double, std::milli>(Clock::now() - t_polish).count();
      diagnostics->polish_improved = polished[chosen].rr.improved;
    }
    for (const auto& pl : polished)
      deadline_hit = deadline_hit || pl.rr.status == nlp::SolveStatus::kTimeLimit;
  }
  // Flat-region fallback: where every answer ends at F = 0 (each DC path stuck where its rates
  // are stationary, e.g. a UAV whose GTs cannot out-rate its Eves with its common stream off),
  // the direct NLP is also run from the starts themselves, from Ipopt's cold barrier (the
  // starts are far from any answer); the best F is kept. It is decided on the starts' own
  // answers (what the call returns with the revival off), so a copy that ends barely above 0
  // cannot take the fallback away.
  double answer_f = outcomes[best].best_ev.objective;
  if (!polished.empty() && polished[chosen].rr.improved) answer_f = polished[chosen].ev.objective;
  double originals_f = 0.0;
  if (polished.empty()) {
    for (std::size_t i = 0; i < originals; ++i)
      originals_f = std::max(originals_f, outcomes[i].best_ev.objective);
  } else {
    for (std::size_t c = 0; c < polished_originals; ++c)
      originals_f = std::max(originals_f, polished[c].ev.objective);
  }
  std::vector<Refined> flat;
  std::size_t flat_best = starts.size();  // index into flat (starts.size(): none better)
  if (options_.flat_fallback && !deadline_hit && originals_f <= 0.0) {
    nlp::SolverOptions so;
    so.tol = 1e-7;
    so.acceptable_tol = 1e-5;
    so.max_iter = options_.flat_fallback_iterations;
    so.deadline = deadline;
    so.warm_start = false;
    flat = refine_starts(problem, np, starts, so, pool, options_.total_covariance_blocks);
    double f = answer_f;
    for (std::size_t i = 0; i < flat.size(); ++i) {
      deadline_hit = deadline_hit || flat[i].rr.status == nlp::SolveStatus::kTimeLimit;
      if (diagnostics) diagnostics->fallback_ipopt_iterations += flat[i].rr.iterations;
      if (flat[i].ev.objective > f && flat[i].ev.common_constraint_ok(1e-9)) {
        f = flat[i].ev.objective;
        flat_best = i;
      }
    }
  }
  StartOutcome& o = outcomes[best];
  r.precoders = o.best;
  r.evaluation = o.best_ev;
  r.rank_one_residual = o.best_residual;
  r.iterations = o.iterations;
  r.trace = o.recovered;
  r.status = o.converged ? PrecodeStatus::kConverged : PrecodeStatus::kMaxIterations;
  r.message = "start " + o.trace.start + ": " + o.trace.stop_reason;
  if (!polished.empty() && polished[chosen].rr.improved) {
    r.precoders = std::move(polished[chosen].pc);
    r.evaluation = std::move(polished[chosen].ev);
    r.trace.push_back(r.evaluation.objective);
    r.rank_one_residual = 0.0;
    r.message += "; polished by the direct NLP";
  }
  if (flat_best < flat.size()) {
    r.precoders = std::move(flat[flat_best].pc);
    r.evaluation = std::move(flat[flat_best].ev);
    r.trace.push_back(r.evaluation.objective);
    r.rank_one_residual = 0.0;
    r.message = "every answer at F = 0; the direct NLP from start " + starts[flat_best].name +
                " reached F > 0";
    // The answer is the NLP's: its solve's outcome is the status.
    const nlp::SolveStatus st = flat[flat_best].rr.status;
    r.status = st == nlp::SolveStatus::kOptimal || st == nlp::SolveStatus::kAcceptable
                   ? PrecodeStatus::kConverged
                   : PrecodeStatus::kMaxIterations;
  }
  for (auto& out : outcomes) {
    out.trace.final_objective = out.best_ev.objective;
    if (diagnostics) diagnostics->starts.push_back(out.trace);
  }
  if (diagnostics)
    diagnostics->chosen_start =
        flat_best < flat.size() ? starts[flat_best].name + "_fallback" : o.trace.start;
  if (deadline_hit) {
    r.status = PrecodeStatus::kDeadline;
    r.message += " (deadline reached: best feasible iterate so far)";
  }
  return finish();
}

}  // namespace hetuav

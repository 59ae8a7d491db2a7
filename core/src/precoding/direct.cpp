// The direct local NLP baseline over precoding vectors (see baselines.hpp).
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hetuav/precoding/baselines.hpp"
#include "hetuav/precoding/s2dc.hpp"
#include "nlp/quad_log_nlp.hpp"
#include "precoding/precoding_common.hpp"

namespace hetuav {
namespace {

using namespace detail;
using nlp::QuadLogRow;
using Clock = std::chrono::steady_clock;

// Rows' violation (max norm, in the rows' own units: bits for the rate rows, ratios X / X0 for
// the slack rows) under which an iterate of the direct NLP counts as feasible for
// nlp::SolverOptions::best_iterate_violation. It only picks candidates: every candidate is
// evaluated exactly (and its common streams repaired) before it is kept.
constexpr double kDirectBestIterateViolation = 1e-7;

// Builds the exact epigraph NLP over rank-one factors (one column per stream) at a start.
// Each log2 X is replaced by log2 y + log2 X(start) with a slack y bounded so that the model
// can only under-state secrecy: y <= X/X0 where log2 X helps (it enters a "<= 0" row with a
// minus sign: GT numerators, Eve denominators), y >= X/X0 where it hurts. At an optimum the
// slacks are tight, so the model is exact.
struct DirectModel {
  std::unique_ptr<nlp::QuadLogNlp> nlp;
  std::vector<std::vector<int>> block;
  std::vector<CMat> basis;  // per block: w = U z (empty: the identity)
};

DirectModel build_direct(const PrecodingProblem& np, const Iterate& start, const Evaluation& ev,
                         bool totals) {
  const int K = np.uavs();
  const RsmaTerms T{np};
  // A UAV whose common stream is off at the start keeps it off: at w_c = 0 its common rates
  // and their gradients vanish (the rates are quadratic in w_c), so its common rows would be
  // active constraints without a gradient, a KKT system Ipopt can only regularise into its
  // restoration phase. S2DC switches such streams off the same way (sanitise_common).
  std::vector<std::vector<bool>> variable(static_cast<std::size_t>(K));
  std::vector<bool> common_on(static_cast<std::size_t>(K), false);
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const std::size_t n = np.served[uk].size();
    variable[uk].assign(n + 1, n > 0);
    common_on[uk] = n > 0 && !start[uk].empty() && start[uk].front().squaredNorm() > 0.0;
    variable[uk][0] = common_on[uk];
  }
  NlpBuilder nb(np, variable, 1, nlp::BlockForm::kCholesky, &start, totals);  // no phase gauge
  // sign * log2 X added to a "row <= 0" through a slack that can only over-state the row:
  // +log2 X gets y >= X/X0, -log2 X gets y <= X/X0.
  auto add_log = [&](QuadLogRow& row, const Affine& X, double sign) {
    const double x0 = X.value(start);
    nb.add_log(row, X, x0, x0, /*upper=*/sign < 0, sign);
  };
  const int phi = nb.scalar(-nlp::kInf, nlp::kInf, ev.objective);
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const auto& served = np.served[uk];
    const int n = static_cast<int>(served.size());
    if (n == 0) continue;
    const std::vector<int> eves = np.eves_of(k);
    const double tau0 = ev.uavs[uk].max_eve_common_rate;
    const int c = common_on[uk] ? nb.scalar(0.0, nlp::kInf,
                                            std::max(0.0, ev.uavs[uk].min_gt_common_rate - tau0))
                                : -1;
    const int tau = eves.empty() || !common_on[uk] ? -1 : nb.scalar(0.0, nlp::kInf, tau0);
    if (c >= 0) {             // the common rows (tau >= 0 whenever Eves exist and c does)
      for (int i : served) {  // c + tau <= log2 B_i - log2 N_i
        QuadLogRow r;
        r.linear.emplace_back(c, 1.0);
        if (tau >= 0) r.linear.emplace_back(tau, 1.0);
        add_log(r, T.gt_B(k, i), -1.0);
        add_log(r, T.gt_N(k, i), +1.0);
        r.hi = 0.0;
        nb.row(std::move(r));
      }
      for (int e : eves) {  // log2 U_e - log2 Z_e <= tau
        QuadLogRow r;
        add_log(r, T.eve_U(k, e), +1.0);
        add_log(r, T.eve_Z(k, e), -1.0);
        r.linear.emplace_back(tau, -1.0);
        r.hi = 0.0;
        nb.row(std::move(r));
      }
    }
    for (int j = 0; j < n; ++j) {
      const int i = served[static_cast<std::size_t>(j)];
      int sigma = -1;
      if (!eves.empty()) {
        sigma = nb.scalar(0.0, nlp::kInf, ev.max_eve_private_rate(k, static_cast<std::size_t>(j)));
        for (int e : eves) {  // log2 U_e - log2 Y_ej <= sigma
          QuadLogRow r;
          add_log(r, T.eve_U(k, e), +1.0);
          add_log(r, T.eve_Y(k, e, j), -1.0);
          r.linear.emplace_back(sigma, -1.0);
          r.hi = 0.0;
          nb.row(std::move(r));
        }
      }
      QuadLogRow r;  // phi <= c/n + log2 N_i - log2 D_i - sigma
      r.linear.emplace_back(phi, 1.0);
      if (c >= 0) r.linear.emplace_back(c, -1.0 / n);
      add_log(r, T.gt_N(k, i), -1.0);
      add_log(r, T.gt_D(k, i, j), +1.0);
      if (sigma >= 0) r.linear.emplace_back(sigma, 1.0);
      r.hi = 0.0;
      nb.row(std::move(r));
    }
  }
  QuadLogRow f;
  f.linear.emplace_back(phi, -1.0);
  DirectModel m;
  m.block = nb.blocks();
  m.basis = nb.bases();
  m.nlp = nb.build(std::move(f), start);
  return m;
}

}  // namespace

namespace detail {

RefineResult refine_direct(const PrecodingProblem& problem, const PrecodingProblem& np,
                           Precoders& pc, Evaluation& ev, const nlp::SolverOptions& so,
                           bool totals) {
  Iterate start = iterate_from(problem, pc, 1);
  const Evaluation nev = evaluate_gains(np, gains_of_iterate(np, start));
  DirectModel m = build_direct(np, start, nev, totals);
  // The NLP is nonconvex: its path can reach an optimum and then wander off (through
  // infeasible points, to the iteration limit or the deadline), so its best feasible iterate is
  // a candidate beside its last one.
  nlp::SolverOptions o = so;
  o.best_iterate_violation = kDirectBestIterateViolation;
  const nlp::SolveResult res = nlp::solve(*m.nlp, o);
  RefineResult rr{res.status, res.iterations, false};
  // The precoders of a point of the NLP, evaluated exactly (the model's phi is only a bound).
  auto consider = [&](const std::vector<double>& xs) {
    Iterate x = start;
    for (std::size_t k = 0; k < x.size(); ++k) {
      for (std::size_t st = 0; st < x[k].size(); ++st)
        if (const int b = m.block[k][st]; b >= 0) {
          const CMat z = m.nlp->block_value(xs.data(), b);
          const CMat& U = m.basis[static_cast<std::size_t>(b)];
          x[k][st] = U.size() == 0 ? z : CMat(U * z);
        }
      project_power(x[k]);
    }
    Precoders cand = recover(problem, x);
    Evaluation e = evaluate(problem, cand);
    repair_common(problem, cand, e);
    if (e.objective > ev.objective) {
      pc = std::move(cand);
      ev = std::move(e);
      rr.improved = true;
    }
  };
  if (!res.x.empty()) consider(res.x);
  if (!res.best_x.empty() && res.best_x != res.x) consider(res.best_x);
  return rr;
}

std::vector<Refined> refine_starts(const PrecodingProblem& problem, const PrecodingProblem& np,
                                   const std::vector<Start>& starts, const nlp::SolverOptions& so,
                                   WorkerPool& pool, bool totals) {
  std::vector<Refined> out(starts.size());
  pool.run(static_cast<int>(starts.size()), [&](int i) {
    Refined& o = out[static_cast<std::size_t>(i)];
    o.pc = starts[static_cast<std::size_t>(i)].precoders;
    o.ev = evaluate(problem, o.pc);
    repair_common(problem, o.pc, o.ev);
    o.rr = refine_direct(problem, np, o.pc, o.ev, so, totals);
  });
  return out;
}

}  // namespace detail

void DirectOptions::validate() const {
  if (max_iterations < 1) throw std::invalid_argument("direct max_iterations must be >= 1");
  if (!(tolerance > 0.0 && tolerance < 1.0))
    throw std::invalid_argument("direct tolerance must be in (0, 1)");
  if (deadline_ms && !(std::isfinite(*deadline_ms) && *deadline_ms > 0.0))
    throw std::invalid_argument("deadline_ms must be finite and > 0");
  if (!(mrt_common_fraction >= 0.0 && mrt_common_fraction < 1.0))
    throw std::invalid_argument("mrt_common_fraction must be in [0, 1)");
  if (threads < 1 || threads > 64) throw std::invalid_argument("direct threads must be in 1..64");
}

DirectPrecoder::DirectPrecoder(DirectOptions options) : options_(options) { options_.validate(); }

PrecodeReport DirectPrecoder::precode(const PrecodingProblem& problem,
                                      const Precoders* warm_start) {
  const auto t0 = Clock::now();
  problem.validate();
  if (warm_start) check_shapes(problem, *warm_start);
  PrecodeReport r;
  r.method = "direct";
  auto finish = [&]() {
    r.solve_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    return r;
  };
  if (problem.served_count() == 0) {
    r = no_served_report(problem, r.method);
    return finish();
  }
  const auto deadline = deadline_after(t0, options_.deadline_ms);
  const PrecodingProblem np = normalise(problem);
  // The starts are independent: they run on `threads` threads, the best is picked in start order
  // (the answer does not depend on the thread count).
  const std::vector<Start> starts =
      standard_starts(problem, warm_start, true, true, options_.mrt_common_fraction);
  nlp::SolverOptions so;
  so.tol = options_.tolerance;
  so.acceptable_tol = std::max(options_.tolerance, 1e-5);
  so.max_iter = options_.max_iterations;
  so.deadline = deadline;
  so.warm_start = false;
  std::vector<Refined> outcomes = refine_starts(
      problem, np, starts, so, start_pool(options_.threads), options_.total_covariances);
  bool have = false, hit_deadline = false, hit_limit = false;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    Refined& o = outcomes[i];
    r.iterations += o.rr.iterations;
    hit_deadline = hit_deadline || o.rr.status == nlp::SolveStatus::kTimeLimit;
    hit_limit = hit_limit || o.rr.status == nlp::SolveStatus::kIterationLimit;
    r.trace.push_back(o.ev.objective);
    if (!have || o.ev.objective > r.evaluation.objective) {
      have = true;
      r.precoders = std::move(o.pc);
      r.evaluation = std::move(o.ev);
      r.message = "best start: " + starts[i].name;
    }
  }
  r.status = hit_deadline ? PrecodeStatus::kDeadline
                          : (hit_limit ? PrecodeStatus::kMaxIterations : PrecodeStatus::kConverged);
  return finish();
}

bool is_precoder_method(std::string_view m) {
  return m == "s2dc" || m == "mrt" || m == "zf" || m == "direct";
}

std::unique_ptr<Precoder> make_precoder(std::string_view method, const MethodOptions& o) {
  if (method == "s2dc") {
    S2dcOptions s;
    s.max_iterations = o.max_iterations;
    s.tolerance = o.tolerance;
    s.deadline_ms = o.deadline_ms;
    s.threads = o.threads;
    return std::make_unique<S2dcPrecoder>(s);
  }
  if (method == "mrt") return std::make_unique<MrtPrecoder>();
  if (method == "zf") return std::make_unique<ZfPrecoder>();
  if (method == "direct") {
    DirectOptions d;
    d.max_iterations = std::max(50, 20 * o.max_iterations);
    d.deadline_ms = o.deadline_ms;
    d.threads = o.threads;
    return std::make_unique<DirectPrecoder>(d);
  }
  throw std::invalid_argument("unknown method '" + std::string(method) +
                              "' (available: s2dc, mrt, zf, direct)");
}

}  // namespace hetuav

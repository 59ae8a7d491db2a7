#include "hetuav/s2dc.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "hetuav/random.hpp"
#include "nlp/quad_log_nlp.hpp"

namespace hetuav {
namespace {

using nlp::CMat;
using nlp::QuadLogNlp;
using nlp::QuadLogRow;
using Clock = std::chrono::steady_clock;
constexpr double kLn2 = std::numbers::ln2;

// ---------------------------------------------------------------------------------------------
// Normalised problem and SDR iterates.

// h' = h sqrt(Pmax_k) / sigma, noise 1, budget 1: gains are SNRs at full power.
PrecodingProblem normalise(const PrecodingProblem& in) {
  PrecodingProblem p = in;
  const double inv_sigma = 1.0 / std::sqrt(in.noise_w);
  for (std::size_t k = 0; k < p.served.size(); ++k) {
    const double s = std::sqrt(in.max_power_w[k]) * inv_sigma;
    for (auto& h : p.channels.gt[k]) h *= s;
    for (auto& h : p.channels.eve[k]) h *= s;
    p.max_power_w[k] = 1.0;
  }
  p.noise_w = 1.0;
  return p;
}

// V[k][s]: factor of stream s of UAV k (s = 0 common, 1 + j private j); W = V V^H.
using Iterate = std::vector<std::vector<CMat>>;

double lambda_max(const CMat& V, CMat* eigvec = nullptr) {
  const CMat W = V * V.adjoint();
  Eigen::SelfAdjointEigenSolver<CMat> es(W);
  const Eigen::Index top = W.rows() - 1;
  if (eigvec) *eigvec = es.eigenvectors().col(top);
  return std::max(0.0, es.eigenvalues()[top]);
}

StreamGains gains_of_iterate(const PrecodingProblem& np, const Iterate& it) {
  StreamGains g;
  const std::size_t K = it.size();
  g.gt.resize(K);
  g.eve.resize(K);
  for (std::size_t k = 0; k < K; ++k) {
    auto stream_gains = [&](const CVec& h) {
      std::vector<double> out;
      for (const CMat& V : it[k]) out.push_back((V.adjoint() * h).squaredNorm());
      return out;
    };
    for (const auto& h : np.channels.gt[k]) g.gt[k].push_back(stream_gains(h));
    for (const auto& h : np.channels.eve[k]) g.eve[k].push_back(stream_gains(h));
    double p = 0.0;
    for (const CMat& V : it[k]) p += V.squaredNorm();
    g.power_w.push_back(p);
  }
  return g;
}

double penalty_sum(const Iterate& it) {  // sum over streams of lambda_max(W) - tr(W) (<= 0)
  double s = 0.0;
  for (const auto& u : it)
    for (const CMat& V : u) {
      const double tr = V.squaredNorm();
      if (tr > 0.0) s += lambda_max(V) - tr;
    }
  return s;
}

double rank_residual(const Iterate& it) {
  double r = 0.0;
  for (const auto& u : it)
    for (const CMat& V : u) {
      const double tr = V.squaredNorm();
      if (tr > 1e-12) r = std::max(r, (tr - lambda_max(V)) / tr);
    }
  return r;
}

// Rank-one recovery p = sqrt(lambda_max) v, back in watts.
Precoders recover(const PrecodingProblem& original, const Iterate& it) {
  Precoders out = zero_precoders(original);
  for (std::size_t k = 0; k < it.size(); ++k) {
    const double scale = std::sqrt(original.max_power_w[k]);
    for (std::size_t s = 0; s < it[k].size(); ++s) {
      CMat v;
      const double lm = lambda_max(it[k][s], &v);
      const CVec p = scale * std::sqrt(lm) * v.col(0);
      if (s == 0) {
        out[k].common = p;
      } else {
        out[k].priv[s - 1] = p;
      }
    }
  }
  return out;
}

// Scales one UAV's factors into the normalised budget sum tr(W) <= 1.
void project_power(std::vector<CMat>& streams) {
  double power = 0.0;
  for (const CMat& V : streams) power += V.squaredNorm();
  if (power > 1.0)
    for (CMat& V : streams) V /= std::sqrt(power);
}

// Rank-one rounding can leave a tiny common-secrecy violation (Rc_e slightly above Rc_i). For
// each UAV that violates it, scale its common stream down (bisection; 0 always satisfies it).
void repair_common(const PrecodingProblem& problem, Precoders& pc, Evaluation& ev) {
  constexpr double kTol = 1e-9;
  for (std::size_t k = 0; k < pc.size(); ++k) {
    auto violation = [&](const Evaluation& e) {
      return e.uavs[k].max_eve_common_rate - e.uavs[k].min_gt_common_rate;
    };
    if (problem.served[k].empty() || violation(ev) <= kTol) continue;
    const CVec c = pc[k].common;
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      pc[k].common = mid * c;
      (violation(evaluate(problem, pc)) <= kTol ? lo : hi) = mid;
    }
    pc[k].common = lo * c;
    ev = evaluate(problem, pc);
  }
}

// Rank-one start from precoders (watts), with a small deterministic perturbation on the other
// columns so the SDR can leave rank one, scaled into the normalised budget.
Iterate iterate_from(const PrecodingProblem& original, const Precoders& pc) {
  const int M = original.antennas;
  Iterate it(pc.size());
  Rng rng(0x5344'5243);  // fixed: starts are reproducible
  for (std::size_t k = 0; k < pc.size(); ++k) {
    const double inv = 1.0 / std::sqrt(original.max_power_w[k]);
    auto make = [&](const CVec& p) {
      CMat V = CMat::Zero(M, M);
      const double n = p.norm() * inv;
      if (n == 0.0) return V;
      V.col(0) = p * inv;
      for (int c = 1; c < M; ++c)
        for (int m = 0; m < M; ++m)
          V(m, c) = 1e-3 * n * std::complex<double>(rng.normal(), rng.normal());
      return V;
    };
    it[k].push_back(original.served[k].empty() ? CMat::Zero(M, M) : make(pc[k].common));
    for (const auto& p : pc[k].priv) it[k].push_back(make(p));
    project_power(it[k]);
  }
  return it;
}

// ---------------------------------------------------------------------------------------------
// The convex surrogate of one DC step.

// An affine function of stream gains: c0 + sum coef * ||V_(k,s)^H h||^2.
struct Affine {
  double c0 = 1.0;
  struct Term {
    int k, s;
    double coef;
    const CVec* h;
  };
  std::vector<Term> terms;
  double value(const Iterate& it) const {
    double v = c0;
    for (const auto& t : terms)
      v += t.coef *
           (it[static_cast<std::size_t>(t.k)][static_cast<std::size_t>(t.s)].adjoint() * *t.h)
               .squaredNorm();
    return v;
  }
};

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
};

Surrogate build_surrogate(const StepInputs& in) {
  const PrecodingProblem& np = *in.np;
  const Iterate& it = *in.it;
  const int K = np.uavs();
  const int M = np.antennas;

  Surrogate sg;
  sg.block.resize(static_cast<std::size_t>(K));
  int blocks = 0;
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const int n = static_cast<int>(np.served[uk].size());
    sg.block[uk].assign(static_cast<std::size_t>(n + 1), -1);
    if (n == 0) continue;
    if (in.common_on[uk]) sg.block[uk][0] = blocks++;
    for (int j = 0; j < n; ++j) sg.block[uk][static_cast<std::size_t>(j + 1)] = blocks++;
  }

  // Scalars: phi, c_k, tau_k, sigma_kj, slacks (allocated on demand).
  struct ScalarSpec {
    double lo, hi, start;
  };
  std::vector<ScalarSpec> scalars;
  auto new_scalar = [&](double lo, double hi, double start) {
    scalars.push_back({lo, hi, start});
    return static_cast<int>(scalars.size()) - 1;
  };
  std::vector<QuadLogRow> rows;

  auto add_terms = [&](QuadLogRow& row, const Affine& a, double scale) {
    for (const auto& t : a.terms) {
      const int b = sg.block[static_cast<std::size_t>(t.k)][static_cast<std::size_t>(t.s)];
      if (b < 0) continue;
      row.quad.emplace_back(b, (scale * t.coef) * (*t.h * t.h->adjoint()));
    }
  };
  // Slack for log2 X: y <= X(W) / X(W^l), y >= 1 / X(W^l), started at 1, so that
  // log2 X >= log2 y + log2 X(W^l). Scaling by the iterate's value keeps every slack and its row
  // of order one whatever the SNR. Returns the slack's index and the constant log2 X(W^l).
  auto slack = [&](const Affine& X) {
    const double xl = X.value(it);
    const int y = new_scalar(1.0 / xl, nlp::kInf, 1.0);
    QuadLogRow r;
    r.linear.emplace_back(y, 1.0);
    r.constant = -X.c0 / xl;
    add_terms(r, X, -1.0 / xl);
    r.hi = 0.0;
    rows.push_back(std::move(r));
    return std::pair<int, double>(y, std::log2(xl));
  };
  // Adds kappa * tangent of log2 X at W^l to a row.
  auto add_tangent = [&](QuadLogRow& row, const Affine& X, double kappa) {
    const double xl = X.value(it);
    row.constant += kappa * (std::log2(xl) - 1.0 / kLn2 + X.c0 / (xl * kLn2));
    add_terms(row, X, kappa / (xl * kLn2));
  };
  // Streams of UAV k' seen at a node: all of them (interference) or a subset.
  auto add_all_streams = [&](Affine& a, int kk, const CVec& h) {
    const auto ukk = static_cast<std::size_t>(kk);
    for (std::size_t s = 0; s < np.served[ukk].size() + 1; ++s)
      a.terms.push_back({kk, static_cast<int>(s), 1.0, &h});
  };

  const int phi = new_scalar(-nlp::kInf, nlp::kInf, 0.0);
  double phi_start = std::numeric_limits<double>::infinity();
  const Evaluation& ev = *in.ev;

  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const auto& served = np.served[uk];
    const int n = static_cast<int>(served.size());
    if (n == 0) continue;
    const std::vector<int> eves = np.eves_of(k);

    // Interference-plus-own-private at a GT: N_i = 1 + sum_j' a_(k,j') + sum_{k' covering} Q.
    auto gt_N = [&](int i) {
      Affine a;
      const auto ui = static_cast<std::size_t>(i);
      for (int j = 0; j < n; ++j) a.terms.push_back({k, j + 1, 1.0, &np.channels.gt[uk][ui]});
      for (int kk = 0; kk < K; ++kk)
        if (kk != k && np.gt_coverage[static_cast<std::size_t>(kk)][ui] &&
            !np.served[static_cast<std::size_t>(kk)].empty())
          add_all_streams(a, kk, np.channels.gt[static_cast<std::size_t>(kk)][ui]);
      return a;
    };
    // Eve's common-stream denominator Z_e = 1 + sum_j a_(k,j)(e) + interference.
    auto eve_Z = [&](int e) {
      Affine a;
      const auto ue = static_cast<std::size_t>(e);
      for (int j = 0; j < n; ++j) a.terms.push_back({k, j + 1, 1.0, &np.channels.eve[uk][ue]});
      for (int kk = 0; kk < K; ++kk)
        if (kk != k && np.eve_coverage[static_cast<std::size_t>(kk)][ue] &&
            !np.served[static_cast<std::size_t>(kk)].empty())
          add_all_streams(a, kk, np.channels.eve[static_cast<std::size_t>(kk)][ue]);
      return a;
    };

    // Common part.
    int c = -1, tau = -1;
    double c_start = 0.0;
    if (in.common_on[uk]) {
      const double tau_start = ev.uavs[uk].max_eve_common_rate;
      c_start = std::max(0.0, ev.uavs[uk].min_gt_common_rate - tau_start);
      c = new_scalar(0.0, nlp::kInf, c_start);
      if (!eves.empty()) tau = new_scalar(0.0, nlp::kInf, tau_start);
      for (int i : served) {
        Affine N = gt_N(i);
        Affine B = N;
        B.terms.push_back({k, 0, 1.0, &np.channels.gt[uk][static_cast<std::size_t>(i)]});
        const auto [yB, lB] = slack(B);
        QuadLogRow r;  // c + tau - log2 B + tangent(log2 N) <= 0
        r.linear.emplace_back(c, 1.0);
        if (tau >= 0) r.linear.emplace_back(tau, 1.0);
        r.logs.emplace_back(yB, -1.0);
        r.constant -= lB;
        add_tangent(r, N, 1.0);
        r.hi = 0.0;
        rows.push_back(std::move(r));
      }
      for (int e : eves) {
        Affine Z = eve_Z(e);
        Affine U = Z;
        U.terms.push_back({k, 0, 1.0, &np.channels.eve[uk][static_cast<std::size_t>(e)]});
        const auto [yZ, lZ] = slack(Z);
        QuadLogRow r;  // tangent(log2 U) - log2 Z - tau <= 0
        add_tangent(r, U, 1.0);
        r.logs.emplace_back(yZ, -1.0);
        r.constant -= lZ;
        r.linear.emplace_back(tau, -1.0);
        r.hi = 0.0;
        rows.push_back(std::move(r));
      }
    }

    // Private parts and the epigraph rows.
    for (int j = 0; j < n; ++j) {
      const int i = served[static_cast<std::size_t>(j)];
      const auto ui = static_cast<std::size_t>(i);
      QuadLogRow obj;  // phi - c/n - (log2 yN - tangent(log2 D) - sigma) <= 0
      obj.linear.emplace_back(phi, 1.0);
      double s_start = c_start / n;
      if (c >= 0) obj.linear.emplace_back(c, -1.0 / n);
      if (in.priv_on[uk][static_cast<std::size_t>(j)]) {
        int sigma = -1;
        double sigma_start = 0.0;
        if (!eves.empty()) {
          for (const auto& link : ev.eve_links)
            if (link.uav == k)
              sigma_start = std::max(sigma_start, link.private_rate[static_cast<std::size_t>(j)]);
          sigma = new_scalar(0.0, nlp::kInf, sigma_start);
          for (int e : eves) {
            const auto ue = static_cast<std::size_t>(e);
            Affine Z = eve_Z(e);
            Affine U = Z;
            if (in.common_on[uk]) U.terms.push_back({k, 0, 1.0, &np.channels.eve[uk][ue]});
            Affine Y = U;  // U - a_(k,j)(e): drop stream j from the sum
            Y.terms.erase(std::remove_if(Y.terms.begin(), Y.terms.end(),
                                         [&](const Affine::Term& t) {
                                           return t.k == k && t.s == j + 1 &&
                                                  t.h == &np.channels.eve[uk][ue];
                                         }),
                          Y.terms.end());
            const auto [yY, lY] = slack(Y);
            QuadLogRow r;  // tangent(log2 U) - log2 Y - sigma <= 0
            add_tangent(r, U, 1.0);
            r.logs.emplace_back(yY, -1.0);
            r.constant -= lY;
            r.linear.emplace_back(sigma, -1.0);
            r.hi = 0.0;
            rows.push_back(std::move(r));
          }
        }
        Affine N = gt_N(i);
        Affine D = N;
        D.terms.erase(
            std::remove_if(D.terms.begin(), D.terms.end(),
                           [&](const Affine::Term& t) { return t.k == k && t.s == j + 1; }),
            D.terms.end());
        const auto [yN, lN] = slack(N);
        obj.logs.emplace_back(yN, -1.0);
        obj.constant -= lN;
        add_tangent(obj, D, 1.0);
        if (sigma >= 0) obj.linear.emplace_back(sigma, 1.0);
        s_start += ev.gts[ui].private_rate - sigma_start;
      }
      obj.hi = 0.0;
      rows.push_back(std::move(obj));
      phi_start = std::min(phi_start, s_start);
    }
  }

  sg.nlp = std::make_unique<QuadLogNlp>(M, M, blocks, static_cast<int>(scalars.size()));
  QuadLogNlp& q = *sg.nlp;
  scalars[static_cast<std::size_t>(phi)].start = std::isfinite(phi_start) ? phi_start : 0.0;
  for (std::size_t v = 0; v < scalars.size(); ++v)
    q.set_scalar_bounds(static_cast<int>(v), scalars[v].lo, scalars[v].hi);
  // Objective: minimise -phi + mu * sum_W tr(W (I - v v^H)).
  QuadLogRow f;
  f.linear.emplace_back(phi, -1.0);
  std::vector<CMat> start_blocks(static_cast<std::size_t>(blocks));
  for (int k = 0; k < K; ++k)
    for (std::size_t s = 0; s < sg.block[static_cast<std::size_t>(k)].size(); ++s) {
      const int b = sg.block[static_cast<std::size_t>(k)][s];
      if (b < 0) continue;
      const CMat& V = it[static_cast<std::size_t>(k)][s];
      start_blocks[static_cast<std::size_t>(b)] = V;
      CMat v;
      if (V.squaredNorm() > 0.0) {
        lambda_max(V, &v);
      } else {
        const auto& h = np.channels.gt[static_cast<std::size_t>(k)][static_cast<std::size_t>(
            np.served[static_cast<std::size_t>(k)][s == 0 ? 0 : s - 1])];
        v = h.norm() > 0.0 ? CMat(h / h.norm()) : CMat(CMat::Identity(M, 1));
      }
      f.quad.emplace_back(b, in.mu * (CMat::Identity(M, M) - v.col(0) * v.col(0).adjoint()));
    }
  q.set_objective(std::move(f));
  // Power rows: sum_s tr(W_s) <= 1 per UAV.
  for (int k = 0; k < K; ++k) {
    QuadLogRow r;
    for (int b : sg.block[static_cast<std::size_t>(k)])
      if (b >= 0) r.quad.emplace_back(b, CMat::Identity(M, M));
    if (r.quad.empty()) continue;
    r.hi = 1.0;
    rows.push_back(std::move(r));
  }
  for (auto& r : rows) q.add_row(std::move(r));
  q.finalize();
  std::vector<double> start_scalars;
  for (const auto& s : scalars) start_scalars.push_back(s.start);
  q.set_start(start_blocks, start_scalars);
  return sg;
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
  bool converged = false;
  bool hit_deadline = false;
  int iterations = 0;
};

// Switches off common streams whose common secrecy is not positive (or that carry no power).
void sanitise_common(const PrecodingProblem& np, Iterate& it, Evaluation& ev) {
  bool changed = false;
  for (std::size_t k = 0; k < it.size(); ++k) {
    if (np.served[k].empty()) continue;
    const bool off = it[k][0].squaredNorm() <= 1e-10 ||
                     ev.uavs[k].min_gt_common_rate - ev.uavs[k].max_eve_common_rate <= 0.0;
    if (off && it[k][0].squaredNorm() > 0.0) {
      it[k][0].setZero();
      changed = true;
    }
  }
  if (changed) ev = evaluate_gains(np, gains_of_iterate(np, it));
}

StartOutcome run_start(const PrecodingProblem& problem, const PrecodingProblem& np, Iterate it,
                       const S2dcOptions& o, std::optional<Clock::time_point> deadline,
                       std::string name) {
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
  double mu = o.penalty_initial;
  for (int l = 0; l < o.max_iterations; ++l) {
    if (deadline && Clock::now() >= *deadline) {
      out.hit_deadline = true;
      out.trace.stop_reason = "deadline";
      break;
    }
    StepInputs in{&np, &it, &ev, mu, {}, {}};
    for (std::size_t k = 0; k < it.size(); ++k) {
      in.common_on.push_back(!np.served[k].empty() && it[k][0].squaredNorm() > 0.0);
      std::vector<bool> on;
      for (std::size_t j = 0; j < np.served[k].size(); ++j) {
        double eve_max = 0.0;
        for (const auto& link : ev.eve_links)
          if (link.uav == static_cast<int>(k)) eve_max = std::max(eve_max, link.private_rate[j]);
        on.push_back(ev.gts[static_cast<std::size_t>(np.served[k][j])].private_rate - eve_max >=
                     0.0);
      }
      in.priv_on.push_back(std::move(on));
    }
    Surrogate sg = build_surrogate(in);
    nlp::SolverOptions so;
    so.tol = o.ipopt_tolerance;
    so.mu_init = o.ipopt_mu_init;
    so.acceptable_tol = std::max(o.ipopt_tolerance, 1e-6);
    so.max_iter = o.ipopt_max_iterations;
    so.deadline = deadline;
    const nlp::SolveResult res = nlp::solve(*sg.nlp, so);
    out.trace.ipopt_iterations += res.iterations;
    out.trace.step_ipopt_iterations.push_back(res.iterations);
    out.trace.step_status.push_back(nlp::to_string(res.status));
    if (res.status == nlp::SolveStatus::kTimeLimit) {
      out.hit_deadline = true;
      out.trace.stop_reason = "deadline";
      break;
    }
    if (res.x.empty()) {
      out.trace.stop_reason = std::string("solver failed: ") + nlp::to_string(res.status);
      break;
    }
    // Candidate iterate: the solver's blocks, projected into the budget.
    Iterate next = it;
    for (std::size_t k = 0; k < it.size(); ++k) {
      for (std::size_t s = 0; s < sg.block[k].size(); ++s) {
        const int b = sg.block[k][s];
        if (b >= 0) next[k][s] = sg.nlp->block_value(res.x.data(), b);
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
      out.trace.stop_reason = "step did not improve the penalised objective";
      out.converged = true;
      break;
    }
    out.trace.penalised_after.push_back(after);
    double best_after = after;
    if (o.extrapolate) {
      // Accelerated MM: the DC step moves each factor by D = V^{l+1} - V^l; try V^l + t D for
      // t = 2, 4, 8, ... (factors keep W PSD; power projected) while the true penalised
      // objective improves and the common-secrecy constraint holds.
      for (double t = 2.0; t <= 64.0; t *= 2.0) {
        Iterate cand = it;
        for (std::size_t k = 0; k < it.size(); ++k) {
          for (std::size_t s = 0; s < it[k].size(); ++s)
            cand[k][s] = it[k][s] + t * (next[k][s] - it[k][s]);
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
    const double gain = best_after - before;
    it = std::move(next);
    ev = std::move(next_ev);
    sanitise_common(np, it, ev);
    out.trace.objective.push_back(ev.objective);
    record(it);
    ++out.iterations;
    const bool small = gain <= o.tolerance * std::max(std::abs(before), 1e-3);
    const bool rank_ok = rank_residual(it) <= o.rank_tolerance;
    if (small && (rank_ok || mu >= o.penalty_max)) {
      out.converged = true;
      out.trace.stop_reason = rank_ok ? "converged" : "converged (rank-one residual above target)";
      break;
    }
    mu = std::min(mu * o.penalty_growth, o.penalty_max);
  }
  if (out.trace.stop_reason.empty()) out.trace.stop_reason = "max_iterations";
  out.it = std::move(it);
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
  if (ipopt_max_iterations < 1) throw std::invalid_argument("ipopt_max_iterations must be >= 1");
  if (!(ipopt_tolerance > 0.0)) throw std::invalid_argument("ipopt_tolerance must be > 0");
  if (!(ipopt_mu_init > 0.0)) throw std::invalid_argument("ipopt_mu_init must be > 0");
}

Precoders slnr_beams(const PrecodingProblem& problem) {
  Precoders out = zero_precoders(problem);
  const int M = problem.antennas;
  for (std::size_t k = 0; k < out.size(); ++k) {
    const auto& served = problem.served[k];
    if (served.empty()) continue;
    const double P = problem.max_power_w[k];
    const std::vector<int> eves = problem.eves_of(static_cast<int>(k));
    for (std::size_t j = 0; j < served.size(); ++j) {
      CMat B = (problem.noise_w / P) * CMat::Identity(M, M);
      for (int e : eves) {
        const CVec& g = problem.channels.eve[k][static_cast<std::size_t>(e)];
        B += g * g.adjoint();
      }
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
  std::optional<Clock::time_point> deadline;
  if (options_.deadline_ms)
    deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                        std::chrono::duration<double, std::milli>(*options_.deadline_ms));

  PrecodeReport r;
  r.method = "s2dc";
  auto finish = [&]() {
    r.solve_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    return r;
  };
  if (problem.served_count() == 0) {
    r.status = PrecodeStatus::kNoServedGts;
    r.message = "no UAV serves a GT";
    r.precoders = zero_precoders(problem);
    r.evaluation = evaluate(problem, r.precoders);
    r.trace = {0.0};
    return finish();
  }

  const PrecodingProblem np = normalise(problem);
  struct Start {
    std::string name;
    Precoders pc;
  };
  std::vector<Start> starts;
  if (warm_start) {
    Precoders w = *warm_start;
    bool any = false;
    for (std::size_t k = 0; k < w.size(); ++k) {
      const double p = w[k].power();
      any = any || p > 0.0;
      if (p > problem.max_power_w[k]) {
        const double s = std::sqrt(problem.max_power_w[k] / p);
        w[k].common *= s;
        for (auto& v : w[k].priv) v *= s;
      }
    }
    if (any) starts.push_back({"warm", std::move(w)});
  }
  if (options_.use_slnr_start) starts.push_back({"slnr", slnr_beams(problem)});
  if (options_.use_mrt_starts) {
    starts.push_back({"mrt", MrtPrecoder::beams(problem, 0.0)});
    if (options_.mrt_common_fraction > 0.0)
      starts.push_back({"mrt_common", MrtPrecoder::beams(problem, options_.mrt_common_fraction)});
  }
  if (starts.empty()) starts.push_back({"mrt", MrtPrecoder::beams(problem, 0.0)});

  bool have = false;
  bool deadline_hit = false;
  double best_f = -std::numeric_limits<double>::infinity();
  for (const auto& s : starts) {
    if (deadline_hit) break;
    StartOutcome o =
        run_start(problem, np, iterate_from(problem, s.pc), options_, deadline, s.name);
    deadline_hit = deadline_hit || o.hit_deadline;
    Precoders pc = std::move(o.best);
    Evaluation ev = std::move(o.best_ev);
    double residual = o.best_residual;
    // The start itself is a candidate too (the answer is never worse than where it began).
    Evaluation ev0 = evaluate(problem, s.pc);
    if (ev0.objective > ev.objective && ev0.common_constraint_ok(1e-9)) {
      pc = s.pc;
      ev = std::move(ev0);
      residual = 0.0;
      o.recovered.push_back(ev.objective);
    }
    o.trace.final_objective = ev.objective;
    if (diagnostics) diagnostics->starts.push_back(o.trace);
    if (!have || ev.objective > best_f) {
      have = true;
      best_f = ev.objective;
      r.precoders = std::move(pc);
      r.evaluation = std::move(ev);
      r.trace = o.recovered;
      r.iterations = o.iterations;
      r.rank_one_residual = residual;
      r.status = o.converged ? PrecodeStatus::kConverged : PrecodeStatus::kMaxIterations;
      r.message = "start " + s.name + ": " + o.trace.stop_reason;
      if (diagnostics) diagnostics->chosen_start = s.name;
    }
  }
  if (deadline_hit) {
    r.status = PrecodeStatus::kDeadline;
    r.message += " (deadline reached: best feasible iterate so far)";
  }
  return finish();
}

}  // namespace hetuav

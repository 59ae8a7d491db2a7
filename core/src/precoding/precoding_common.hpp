// Internal machinery shared by the S2DC and direct-NLP precoders: the noise-normalised problem,
// factor iterates W = V V^H, rank-one recovery, budget projection, the common-constraint repair,
// the standard starts, and affine stream-gain expressions (the arguments of every rate's logs).
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hetuav/precoding/precoder.hpp"
#include "hetuav/runtime/worker_pool.hpp"
#include "nlp/quad_log_nlp.hpp"

namespace hetuav::detail {

using nlp::CMat;

/// The wall-clock deadline `ms` after t0 (none when ms is empty).
/// The process-wide pool that multistart precoders spread their starts over: one per thread
/// count, started on first use and kept for the process's lifetime.
WorkerPool& start_pool(int threads);

std::optional<std::chrono::steady_clock::time_point> deadline_after(
    std::chrono::steady_clock::time_point t0, std::optional<double> ms);
/// The report of a problem where no UAV serves a GT: every UAV silent, status no_served_gts.
PrecodeReport no_served_report(const PrecodingProblem& problem, const std::string& method);

/// h' = h sqrt(Pmax_k) / sigma, noise 1, budget 1: gains are SNRs at full power.
PrecodingProblem normalise(const PrecodingProblem& in);

/// V[k][s]: factor of stream s of UAV k (s = 0 common, 1 + j private j); W = V V^H.
using Iterate = std::vector<std::vector<CMat>>;

double lambda_max(const CMat& V, CMat* eigvec = nullptr);
StreamGains gains_of_iterate(const PrecodingProblem& np, const Iterate& it);
/// sum over streams of lambda_max(W) - tr(W) (<= 0).
double penalty_sum(const Iterate& it);
/// max over streams of (tr W - lambda_max) / tr W.
double rank_residual(const Iterate& it);
/// The Cholesky factor L (M x M, lower triangular, real diagonal >= 0) with L L^H = V V^H.
CMat cholesky_factor(const CMat& V);
/// Rank-one recovery p = sqrt(lambda_max) v, back in watts.
Precoders recover(const PrecodingProblem& original, const Iterate& it);
/// Scales one UAV's factors into the normalised budget sum tr(W) <= 1.
void project_power(std::vector<CMat>& streams);
/// Scales down the common stream of every UAV that violates Rc_i >= Rc_e (bisection).
void repair_common(const PrecodingProblem& problem, Precoders& pc, Evaluation& ev);
/// Factor iterate of precoders (watts) with `columns` columns; extra columns get a small
/// deterministic perturbation so an SDR can leave rank one. Scaled into the budget.
Iterate iterate_from(const PrecodingProblem& original, const Precoders& pc, int columns);

/// True when two precoder sets are the same beams to `relative` (per stream, of the larger
/// norm): e.g. null-steering that fell back to the matched filter for every UAV (M <= |E_k|)
/// duplicates the matched-filter start.
bool same_beams(const Precoders& a, const Precoders& b, double relative = 1e-12);

/// A named starting point.
struct Start {
  std::string name;
  Precoders precoders;
};
/// SLNR and null-steering beams with the common stream off, matched filter without and with a
/// common stream (share `mrt_common_fraction`, skipped when 0), and the caller's warm start (first,
/// scaled into the budget) when it carries power. A start whose beams repeat an earlier start's
/// (null-steering that fell back to the matched filter everywhere) is left out.
std::vector<Start> standard_starts(const PrecodingProblem& problem, const Precoders* warm,
                                   bool slnr, bool mrt, double mrt_common_fraction);

/// An affine function of stream gains: c0 + sum coef * ||V_(k,s)^H h||^2.
struct Affine {
  double c0 = 1.0;
  struct Term {
    int k, s;
    double coef;
    const CVec* h;
  };
  std::vector<Term> terms;
  double value(const Iterate& it) const;
  /// A copy without the terms of stream (k, s).
  Affine without(int k, int s) const;
};

/// The arguments of the logs of every rate of docs/model.md sections 6-7 (noise 1):
/// GT i of UAV k: N = 1 + own privates + interference, B = N + common, D = N - own private;
/// Eve e of UAV k: Z = 1 + privates + interference, U = Z + common, Y = U - private j.
/// Silent UAVs contribute nothing; streams that are not variables simply carry zero factors.
struct RsmaTerms {
  const PrecodingProblem& np;
  Affine gt_N(int k, int i) const;
  Affine gt_B(int k, int i) const;
  Affine gt_D(int k, int i, int j) const { return gt_N(k, i).without(k, j + 1); }
  Affine eve_Z(int k, int e) const;
  Affine eve_U(int k, int e) const;
  Affine eve_Y(int k, int e, int j) const { return eve_U(k, e).without(k, j + 1); }
};

/// Local refinement by the exact direct NLP over rank-one vectors, started at `pc`; replaces
/// (pc, ev) when it finds a higher F (implemented in direct.cpp).
struct RefineResult {
  nlp::SolveStatus status = nlp::SolveStatus::kNumericalError;
  int iterations = 0;
  bool improved = false;
};
/// `totals`: the NLP holds each UAV's total covariance (NlpBuilder's `totals`).
RefineResult refine_direct(const PrecodingProblem& problem, const PrecodingProblem& np,
                           Precoders& pc, Evaluation& ev, const nlp::SolverOptions& so,
                           bool totals = true);

/// An answer with its evaluation and the refinement that produced it.
struct Refined {
  Precoders pc;
  Evaluation ev;
  RefineResult rr;
};
/// The direct NLP from each start (its common stream repaired first), the starts spread over
/// `pool`; element i belongs to starts[i] (implemented in direct.cpp). The direct baseline,
/// and S2DC's flat-region fallback.
std::vector<Refined> refine_starts(const PrecodingProblem& problem, const PrecodingProblem& np,
                                   const std::vector<Start>& starts, const nlp::SolverOptions& so,
                                   WorkerPool& pool, bool totals = true);

/// Assembles a QuadLogNlp over stream factors: block map, scalar variables, rows.
class NlpBuilder {
 public:
  /// Maps stream (k, s) to a matrix block when variable[k][s]: M x columns factors (kCholesky:
  /// columns = M, lower triangular).
  /// With `basis` (rank-one blocks only: columns = 1, kCholesky), every block b of a stream that
  /// is nonzero there is held in a basis U_b whose first vector is that stream's direction:
  /// w = U_b z with z_0 real. That fixes each vector's phase (w and w e^{j theta} give one
  /// W = w w^H, a singular direction of every Hessian) on the slice through the start that is
  /// orthogonal to the phase orbit, Im(w_start^H w) = 0; holding w_0 itself real instead is
  /// badly conditioned wherever w_0 is small (the slice is then nearly along the orbit).
  /// With `totals` and M = 2, every UAV whose variable streams hold more than twice M^2 reals
  /// also gets its total covariance T_k = sum_s W_ks as M^2 real scalars (total_scalar), tied
  /// to the streams by M^2 equality rows (linear in the cone form, quadratic in the factor
  /// forms), and a row in which a UAV's streams enter through one channel with one coefficient
  /// (the interference it causes, an Eve's received power) holds T_k instead of them (minus
  /// those it lacks) where that is smaller; the UAV's power row is tr T_k <= 1. Without them
  /// every GT's and Eve's row holds every stream of every UAV that covers it, and the KKT
  /// system's Schur complement on the streams is dense; with them it couples each UAV's own
  /// streams and the totals.
  NlpBuilder(const PrecodingProblem& np, const std::vector<std::vector<bool>>& variable,
             int columns, nlp::BlockForm form = nlp::BlockForm::kFactor,
             const Iterate* basis = nullptr, bool totals = true);
  /// Per block its basis U_b (the stream is U_b z at the block's NLP value z), or an empty
  /// matrix (the identity: the stream is z).
  const std::vector<CMat>& bases() const { return basis_; }
  int block(int k, int s) const {
    return block_[static_cast<std::size_t>(k)][static_cast<std::size_t>(s)];
  }
  const std::vector<std::vector<int>>& blocks() const { return block_; }
  /// The first of UAV k's M^2 total-covariance scalars (see the constructor), or -1.
  int total_scalar(int k) const { return total_[static_cast<std::size_t>(k)]; }
  int scalar(double lo, double hi, double start);
  void row(nlp::QuadLogRow r) { rows_.push_back(std::move(r)); }
  /// Adds scale * (the affine's stream-gain terms) to a row (streams without a block skipped).
  void add_affine(nlp::QuadLogRow& row, const Affine& a, double scale) const;
  /// Slack y for log2 X, scaled by the reference value xr: y <= X/xr (upper = true) or
  /// y >= X/xr, started at X(start)/xr. Returns y; log2 X ~ log2 y + log2 xr.
  /// Returns -1 (no slack, no row) when no term of X is a variable stream: X is then the
  /// constant xr, log2 X = log2 xr, and a slack would be pinned between its bound 1 and its row
  /// (an NLP without an interior, which Ipopt's restoration phase fails on).
  int slack(const Affine& X, double xr, double start, bool upper);
  /// Adds coef * log2 X to a row as coef * (log2 y + log2 xr), y = slack(X, xr, start, upper);
  /// where X is the constant xr (no slack) only coef * log2 xr. The one place that rule lives.
  void add_log(nlp::QuadLogRow& row, const Affine& X, double xr, double start, bool upper,
               double coef);
  /// Adds kappa * (tangent of log2 X at the point where X = xl) to a row.
  void add_tangent(nlp::QuadLogRow& row, const Affine& X, double xl, double kappa) const;
  /// Builds the NLP with `objective`, adding one power row sum tr(W) <= 1 per UAV; the blocks
  /// start at the factors of `start` (kCholesky: at the Cholesky factors of their V V^H).
  std::unique_ptr<nlp::QuadLogNlp> build(nlp::QuadLogRow objective, const Iterate& start);

 private:
  const PrecodingProblem& np_;
  int columns_;
  nlp::BlockForm form_;
  int blocks_ = 0;
  std::vector<std::vector<int>> block_;
  std::vector<CMat> basis_;  // per block: U_b, or empty (the identity)
  std::vector<int> total_;   // per UAV: the first scalar of T_k, or -1
  // Reals per block: M^2 in the cone form, 2 M columns otherwise.
  int block_reals() const {
    return form_ == nlp::BlockForm::kHermitian ? np_.antennas * np_.antennas
                                               : 2 * np_.antennas * columns_;
  }
  // G in block b's own variables: U_b^H G U_b with a basis, else G.
  CMat in_block(int b, const CMat& G) const;
  struct ScalarSpec {
    double lo, hi, start;
  };
  std::vector<ScalarSpec> scalars_;
  std::vector<nlp::QuadLogRow> rows_;
};

}  // namespace hetuav::detail

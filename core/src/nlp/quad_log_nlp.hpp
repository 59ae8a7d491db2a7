// A structured NLP whose every function is a "quad-log row":
//
//   r(x) = c0 + sum_s tr(V_s^H G_rs V_s) + sum_v a_v x_v + sum_y b_y log2(x_y)
//
// with V_s complex M x C_s matrix blocks of the variable vector (real parts then imaginary parts
// per column), G_rs Hermitian M x M, x_v scalar variables and log2 of positive scalars. SINR-type
// rates, powers and the rank-one penalty are all of this form, so S2DC's convex steps and the
// direct NLP baseline share one exact-derivative implementation:
//   gradient of tr(V^H G V) is 2 G V (split into real/imag parts),
//   its Hessian is 2 [[Re G, -Im G], [Im G, Re G]] per column (constant),
//   the Hessian of b log2(y) is -b / (y^2 ln 2).
//
// Cholesky form (BlockForm::kCholesky, columns = M): every block is held lower triangular with
// a real diagonal >= 0 (the other entries are fixed at 0, which Ipopt removes), so W = L L^H is
// parametrised by its Cholesky factor: M^2 free reals instead of 2 M^2, and unique for W
// positive definite. A full factor V has a rotation gauge (V and V Q give one W for every
// unitary Q), i.e. singular directions of every Hessian, which Ipopt meets with inertia
// corrections and short steps. With columns = 1 (rank-one vectors w, W = w w^H) the form holds
// w's first entry real, of either sign (no bound for the iterates to stop at): it removes the
// phase gauge (w and w e^{j theta} give one W).
//
// Hermitian form (BlockForm::kHermitian, M = 2, columns = M): every block is the matrix W
// itself, 4 reals (W_00, W_11 >= 0, Re W_10, Im W_10), so every tr(G W) is linear and a
// convex problem in W stays convex for Ipopt. W >= 0 is one extra row per block,
//   psd(W) = 2 det(W) / tr(W) = t - |u|^2 / t >= 0,  t = tr(W) / 2, u = ((W_00 - W_11) / 2, W_10),
// i.e. W's second-order cone (t >= |u|), written as t minus a quadratic-over-linear: concave for
// t > 0 (Ipopt keeps the diagonal strictly inside its bounds), so its Lagrangian term is convex
// and a step needs no inertia correction. The factor forms make every lower bound X(W) >= y a
// concave constraint in the factor (X is a convex quadratic there): nonconvex steps that Ipopt
// meets with large Hessian shifts and short steps. block_value returns a factor of W's PSD part.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <vector>

#include "nlp.hpp"

namespace hetuav::nlp {

using CMat = Eigen::MatrixXcd;

enum class BlockForm {
  kFactor,     ///< full M x columns factors
  kCholesky,   ///< M x M lower-triangular factors with a real diagonal >= 0 (or M x 1: entry 0
               ///< real)
  kHermitian,  ///< M = 2: W itself (4 reals) with the concave cone row psd(W) >= 0
};

/// The M^2 reals of a Hermitian M x M matrix, the layout of the Hermitian form's blocks and of
/// NlpBuilder's total covariances: the diagonal, then Re and Im of each entry below it, column
/// by column (M = 2: W_00, W_11, Re W_10, Im W_10).
void hermitian_reals(const CMat& W, double* out);
/// The coefficients of tr(G W) on hermitian_reals(W), G Hermitian: G_ii, then 2 Re G_ij and
/// 2 Im G_ij (i > j), as tr(G W) = sum_i G_ii W_ii + sum_{i>j} 2 Re(conj(G_ij) W_ij).
void trace_coefficients(const CMat& G, double* out);
/// The Hermitian G with tr(G W) = hermitian_reals(W)[e].
CMat real_selector(int M, int e);

struct QuadLogRow {
  double constant = 0.0;
  std::vector<std::pair<int, CMat>> quad;      ///< (block, G) with G Hermitian M x M
  std::vector<std::pair<int, double>> linear;  ///< (scalar, coefficient)
  std::vector<std::pair<int, double>> logs;    ///< (scalar, coefficient of log2)
  double lo = -kInf, hi = kInf;                ///< row bounds (ignored for the objective)
};

class QuadLogNlp final : public SmoothNlp {
 public:
  /// `blocks` matrix blocks of M x columns each, followed by `scalars` scalar variables.
  QuadLogNlp(int antennas, int columns, int blocks, int scalars,
             BlockForm form = BlockForm::kFactor);

  int block_offset(int b) const { return b * block_size_; }
  BlockForm form() const { return form_; }
  int scalar_index(int v) const { return blocks_ * block_size_ + v; }
  void set_scalar_bounds(int v, double lo, double hi);
  void set_objective(QuadLogRow row) { objective_ = std::move(row); }
  int add_row(QuadLogRow row);
  /// Must be called after the rows are added and before solving.
  void finalize();

  void set_start(const std::vector<CMat>& blocks, const std::vector<double>& scalars);
  void set_start_vector(std::vector<double> x0) { x0_ = std::move(x0); }
  /// Sign-safe Lagrangian Hessian (for convex problems in the Hermitian form, whose only
  /// curvature is in log terms and cone rows): that curvature enters with each row's multiplier
  /// clipped to the sign that makes it positive semidefinite (a log term c log2 y of row r
  /// contributes max(-lambda_r c, 0) / (y^2 ln 2); a cone row min(lambda, 0) times its NSD
  /// Hessian); objective terms, and the quadratic terms of the factor forms, stay exact. Ipopt's
  /// multipliers of inequality rows can take the wrong sign while it iterates, which makes the
  /// exact Hessian of a convex problem indefinite and costs inertia corrections. At a solution of a
  /// convex problem every multiplier has the right sign, so the Hessian is exact there. Off by
  /// default; leave it off for nonconvex problems (the direct NLP).
  void set_convex_hessian(bool on) { convex_hessian_ = on; }
  CMat block_value(const double* x, int b) const;
  double row_value(const QuadLogRow& row, const double* x) const;
  const std::vector<QuadLogRow>& rows() const { return rows_; }

  int n() const override { return n_; }
  /// The rows added, then (kHermitian) one cone row per block.
  int m() const override { return static_cast<int>(rows_.size()) + cone_rows_; }
  void bounds(double* x_lo, double* x_hi, double* g_lo, double* g_hi) const override;
  void start(double* x0) const override;
  double f(const double* x) override { return row_value(objective_, x); }
  void grad_f(const double* x, double* grad) override;
  void g(const double* x, double* g) override;
  void jac_structure(std::vector<int>& rows, std::vector<int>& cols) const override;
  void jac_values(const double* x, double* values) override;
  void hess_structure(std::vector<int>& rows, std::vector<int>& cols) const override;
  void hess_values(const double* x, double sigma, const double* lambda, double* values) override;

 private:
  void row_gradient_dense(const QuadLogRow& row, const double* x, double* out) const;
  // Evaluation without allocations: the blocks of x are unpacked once per call into blocks_v_
  // ([block][column][antenna]), then every row reads them.
  void load_blocks(const double* x);
  double cached_row_value(const QuadLogRow& row, const double* x) const;
  // kHermitian: tr(G W) = sum coef * x over the block's 4 reals; the cone row's value,
  // gradient and (lower triangle of the) Hessian.
  double linear_quad(const QuadLogRow& row, const double* x) const;
  static double cone_value(const double* w);
  static void cone_gradient(const double* w, double* grad);
  static void cone_hessian(const double* w, double scale, double* lower);
  // The diagonal Hessian entries of the scalars inside logs (objective and rows).
  void log_hessian(const double* x, double sigma, const double* lambda, double* values) const;
  double cached_quad(const CMat& G, int b) const;                         // tr(V_b^H G V_b)
  void cached_gv(const CMat& G, int b, std::complex<double>* out) const;  // G V_b, M x C

  std::vector<std::complex<double>> blocks_v_;

  int M_, C_, blocks_, scalars_, block_size_, n_;
  BlockForm form_;
  int cone_rows_ = 0;
  std::vector<double> x_lo_, x_hi_, x0_;
  QuadLogRow objective_;
  std::vector<QuadLogRow> rows_;
  // Jacobian layout: for each row, the offsets of its entries.
  std::vector<int> jac_rows_, jac_cols_;
  std::vector<int> row_jac_begin_;
  std::vector<std::vector<int>> row_scalars_;  // each row's scalars in Jacobian order
  // Hessian layout: per block and column the lower triangle of a 2M x 2M block, then log diagonals.
  std::vector<int> hess_rows_, hess_cols_;
  std::vector<int> log_vars_;      // scalars that appear inside a log (diagonal Hessian entries)
  std::vector<int> log_hess_pos_;  // position of each scalar's diagonal entry (-1 if none)
  bool finalized_ = false;
  bool convex_hessian_ = false;
};

}  // namespace hetuav::nlp

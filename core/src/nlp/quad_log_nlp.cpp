#include "quad_log_nlp.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <numbers>
#include <stdexcept>

namespace hetuav::nlp {
namespace {
constexpr double kLn2 = std::numbers::ln2;

// Merges duplicate blocks (summing G) and duplicate scalars, so every (row, variable) pair
// appears once in the Jacobian.
void canonicalise(QuadLogRow& r) {
  std::map<int, CMat> q;
  for (auto& [b, G] : r.quad) {
    auto it = q.find(b);
    if (it == q.end()) {
      q.emplace(b, std::move(G));
    } else {
      it->second += G;
    }
  }
  r.quad.assign(q.begin(), q.end());
  std::map<int, double> lin, lg;
  for (auto [v, a] : r.linear) lin[v] += a;
  for (auto [v, b] : r.logs) lg[v] += b;
  r.linear.assign(lin.begin(), lin.end());
  r.logs.assign(lg.begin(), lg.end());
}

// Sorted union of a row's scalar variables (linear and log).
std::vector<int> scalar_vars(const QuadLogRow& r) {
  std::vector<int> v;
  for (auto [i, a] : r.linear) v.push_back(i);
  for (auto [i, b] : r.logs) v.push_back(i);
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}
}  // namespace

QuadLogNlp::QuadLogNlp(int antennas, int columns, int blocks, int scalars, BlockForm form)
    : M_(antennas), C_(columns), blocks_(blocks), scalars_(scalars), form_(form) {
  if (M_ < 1 || C_ < 1 || blocks_ < 0 || scalars_ < 0)
    throw std::invalid_argument("QuadLogNlp: bad sizes");
  if (form == BlockForm::kCholesky && C_ != M_ && C_ != 1)
    throw std::invalid_argument("QuadLogNlp: the Cholesky form needs columns = M or 1");
  if (form == BlockForm::kHermitian && (M_ != 2 || C_ != 2))
    throw std::invalid_argument("QuadLogNlp: the Hermitian form needs M = columns = 2");
  block_size_ = form == BlockForm::kHermitian ? M_ * M_ : 2 * M_ * C_;
  n_ = blocks_ * block_size_ + scalars_;
  x_lo_.assign(static_cast<std::size_t>(n_), -kInf);
  x_hi_.assign(static_cast<std::size_t>(n_), kInf);
  x0_.assign(static_cast<std::size_t>(n_), 0.0);
  if (form == BlockForm::kCholesky)
    for (int b = 0; b < blocks_; ++b)
      for (int c = 0; c < C_; ++c)
        for (int m = 0; m <= c; ++m) {
          const auto re = static_cast<std::size_t>(block_offset(b) + c * 2 * M_ + m);
          const auto im = re + static_cast<std::size_t>(M_);
          x_hi_[re] = m == c ? kInf : 0.0;  // above the diagonal: 0; the diagonal >= 0, real
          // (a single column: w_0 real of either sign, so no bound the iterates must stop at)
          x_lo_[re] = C_ == 1 ? -kInf : 0.0;
          x_lo_[im] = x_hi_[im] = 0.0;
        }
  if (form == BlockForm::kHermitian) {
    cone_rows_ = blocks_;
    for (int b = 0; b < blocks_; ++b)
      for (int m = 0; m < M_; ++m) x_lo_[static_cast<std::size_t>(block_offset(b) + m)] = 0.0;
  }
}

void hermitian_reals(const CMat& W, double* out) {
  const auto M = static_cast<int>(W.rows());
  for (int i = 0; i < M; ++i) *out++ = W(i, i).real();
  for (int j = 0; j < M; ++j)
    for (int i = j + 1; i < M; ++i) {
      *out++ = W(i, j).real();
      *out++ = W(i, j).imag();
    }
}

void trace_coefficients(const CMat& G, double* out) {
  const auto M = static_cast<int>(G.rows());
  for (int i = 0; i < M; ++i) *out++ = G(i, i).real();
  for (int j = 0; j < M; ++j)
    for (int i = j + 1; i < M; ++i) {
      *out++ = 2.0 * G(i, j).real();
      *out++ = 2.0 * G(i, j).imag();
    }
}

CMat real_selector(int M, int e) {
  CMat G = CMat::Zero(M, M);
  if (e < M) {
    G(e, e) = 1.0;
    return G;
  }
  int at = M;
  for (int j = 0; j < M; ++j)
    for (int i = j + 1; i < M; ++i, at += 2)
      if (e == at || e == at + 1) {
        G(i, j) = e == at ? std::complex<double>(0.5, 0.0) : std::complex<double>(0.0, 0.5);
        G(j, i) = std::conj(G(i, j));
      }
  return G;
}

double QuadLogNlp::linear_quad(const QuadLogRow& row, const double* x) const {
  double v = 0.0;
  double c[4];
  for (const auto& [b, G] : row.quad) {
    trace_coefficients(G, c);
    const double* w = x + block_offset(b);
    v += c[0] * w[0] + c[1] * w[1] + c[2] * w[2] + c[3] * w[3];
  }
  return v;
}

// w = (W_00, W_11, Re W_10, Im W_10); s = tr W > 0, d = det W: psd = 2 d / s.
double QuadLogNlp::cone_value(const double* w) {
  const double s = w[0] + w[1];
  return 2.0 * (w[0] * w[1] - w[2] * w[2] - w[3] * w[3]) / s;
}

void QuadLogNlp::cone_gradient(const double* w, double* grad) {
  const double s = w[0] + w[1], r = w[2] * w[2] + w[3] * w[3];
  grad[0] = 2.0 * (w[1] * w[1] + r) / (s * s);
  grad[1] = 2.0 * (w[0] * w[0] + r) / (s * s);
  grad[2] = -4.0 * w[2] / s;
  grad[3] = -4.0 * w[3] / s;
}

void QuadLogNlp::cone_hessian(const double* w, double scale, double* lower) {
  // Row-wise lower triangle of the 4 x 4 Hessian (00, 10, 11, 20, 21, 22, 30, 31, 32, 33).
  const double s = w[0] + w[1], r = w[2] * w[2] + w[3] * w[3];
  const double s2 = s * s, s3 = s2 * s, d = w[0] * w[1] - r;
  lower[0] = scale * -4.0 * (w[1] * w[1] + r) / s3;
  lower[1] = scale * 4.0 * d / s3;
  lower[2] = scale * -4.0 * (w[0] * w[0] + r) / s3;
  lower[3] = lower[4] = scale * 4.0 * w[2] / s2;
  lower[5] = scale * -4.0 / s;
  lower[6] = lower[7] = scale * 4.0 * w[3] / s2;
  lower[8] = 0.0;
  lower[9] = scale * -4.0 / s;
}

void QuadLogNlp::set_scalar_bounds(int v, double lo, double hi) {
  x_lo_[static_cast<std::size_t>(scalar_index(v))] = lo;
  x_hi_[static_cast<std::size_t>(scalar_index(v))] = hi;
}

int QuadLogNlp::add_row(QuadLogRow row) {
  if (finalized_) throw std::logic_error("QuadLogNlp: add_row after finalize");
  rows_.push_back(std::move(row));
  return static_cast<int>(rows_.size()) - 1;
}

void QuadLogNlp::finalize() {
  canonicalise(objective_);
  for (auto& r : rows_) canonicalise(r);
  // Jacobian.
  jac_rows_.clear();
  jac_cols_.clear();
  row_jac_begin_.clear();
  row_scalars_.clear();
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    row_jac_begin_.push_back(static_cast<int>(jac_rows_.size()));
    for (const auto& [b, G] : rows_[r].quad)
      for (int j = 0; j < block_size_; ++j) {
        jac_rows_.push_back(static_cast<int>(r));
        jac_cols_.push_back(block_offset(b) + j);
      }
    row_scalars_.push_back(scalar_vars(rows_[r]));
    for (int v : row_scalars_.back()) {
      jac_rows_.push_back(static_cast<int>(r));
      jac_cols_.push_back(scalar_index(v));
    }
  }
  for (int b = 0; b < cone_rows_; ++b) {  // cone rows: the block's entries
    row_jac_begin_.push_back(static_cast<int>(jac_rows_.size()));
    for (int j = 0; j < block_size_; ++j) {
      jac_rows_.push_back(static_cast<int>(rows_.size()) + b);
      jac_cols_.push_back(block_offset(b) + j);
    }
  }
  row_jac_begin_.push_back(static_cast<int>(jac_rows_.size()));
  // Hessian: every block's column blocks (kHermitian: the block's lower triangle, nonzero in
  // its cone row only), then the diagonal of every scalar inside a log.
  hess_rows_.clear();
  hess_cols_.clear();
  const int columns = form_ == BlockForm::kHermitian ? 1 : C_;
  const int width = form_ == BlockForm::kHermitian ? block_size_ : 2 * M_;
  for (int b = 0; b < blocks_; ++b)
    for (int c = 0; c < columns; ++c) {
      const int base = block_offset(b) + c * width;
      for (int i = 0; i < width; ++i)
        for (int j = 0; j <= i; ++j) {
          hess_rows_.push_back(base + i);
          hess_cols_.push_back(base + j);
        }
    }
  std::vector<bool> in_log(static_cast<std::size_t>(scalars_), false);
  for (auto [v, b] : objective_.logs) in_log[static_cast<std::size_t>(v)] = true;
  for (const auto& r : rows_)
    for (auto [v, b] : r.logs) in_log[static_cast<std::size_t>(v)] = true;
  log_vars_.clear();
  log_hess_pos_.assign(static_cast<std::size_t>(scalars_), -1);
  for (int v = 0; v < scalars_; ++v)
    if (in_log[static_cast<std::size_t>(v)]) {
      log_hess_pos_[static_cast<std::size_t>(v)] = static_cast<int>(hess_rows_.size());
      log_vars_.push_back(v);
      hess_rows_.push_back(scalar_index(v));
      hess_cols_.push_back(scalar_index(v));
    }
  finalized_ = true;
}

void QuadLogNlp::set_start(const std::vector<CMat>& blocks, const std::vector<double>& scalars) {
  if (static_cast<int>(blocks.size()) != blocks_ || static_cast<int>(scalars.size()) != scalars_)
    throw std::invalid_argument("QuadLogNlp::set_start: wrong sizes");
  for (int b = 0; b < blocks_; ++b) {
    const CMat& V = blocks[static_cast<std::size_t>(b)];
    if (form_ == BlockForm::kHermitian) {
      hermitian_reals(V * V.adjoint(), x0_.data() + block_offset(b));
      continue;
    }
    for (int c = 0; c < C_; ++c)
      for (int m = 0; m < M_; ++m) {
        const std::size_t at = static_cast<std::size_t>(block_offset(b) + c * 2 * M_ + m);
        x0_[at] = V(m, c).real();
        x0_[at + static_cast<std::size_t>(M_)] = V(m, c).imag();
      }
  }
  for (int v = 0; v < scalars_; ++v)
    x0_[static_cast<std::size_t>(scalar_index(v))] = scalars[static_cast<std::size_t>(v)];
}

CMat QuadLogNlp::block_value(const double* x, int b) const {
  if (form_ == BlockForm::kHermitian) {  // a factor of W's PSD part: U sqrt(max(Lambda, 0))
    const double* w = x + block_offset(b);
    CMat W(2, 2);
    W << w[0], std::complex<double>(w[2], -w[3]), std::complex<double>(w[2], w[3]), w[1];
    const Eigen::SelfAdjointEigenSolver<CMat> es(W);
    const Eigen::VectorXd l = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    return es.eigenvectors() * l.asDiagonal();
  }
  CMat V(M_, C_);
  for (int c = 0; c < C_; ++c)
    for (int m = 0; m < M_; ++m) {
      const int at = block_offset(b) + c * 2 * M_ + m;
      V(m, c) = {x[at], x[at + M_]};
    }
  return V;
}

double QuadLogNlp::row_value(const QuadLogRow& row, const double* x) const {
  if (form_ == BlockForm::kHermitian) return cached_row_value(row, x);
  double v = row.constant;
  for (const auto& [b, G] : row.quad) {
    const CMat V = block_value(x, b);
    v += (V.adjoint() * G * V).trace().real();
  }
  for (auto [i, a] : row.linear) v += a * x[scalar_index(i)];
  for (auto [i, c] : row.logs) v += c * std::log2(x[scalar_index(i)]);
  return v;
}

void QuadLogNlp::load_blocks(const double* x) {
  blocks_v_.resize(static_cast<std::size_t>(blocks_) * C_ * M_);
  std::size_t k = 0;
  for (int b = 0; b < blocks_; ++b)
    for (int c = 0; c < C_; ++c) {
      const double* col = x + block_offset(b) + c * 2 * M_;
      for (int m = 0; m < M_; ++m) blocks_v_[k++] = {col[m], col[m + M_]};
    }
}

double QuadLogNlp::cached_quad(const CMat& G, int b) const {
  const std::complex<double>* V = blocks_v_.data() + static_cast<std::size_t>(b) * C_ * M_;
  const std::complex<double>* g = G.data();  // column-major M x M
  double v = 0.0;
  for (int c = 0; c < C_; ++c) {
    const std::complex<double>* vc = V + c * M_;
    for (int j = 0; j < M_; ++j) {
      std::complex<double> gv = 0.0;
      for (int i = 0; i < M_; ++i) gv += std::conj(vc[i]) * g[i + j * M_];
      v += (gv * vc[j]).real();
    }
  }
  return v;
}

void QuadLogNlp::cached_gv(const CMat& G, int b, std::complex<double>* out) const {
  const std::complex<double>* V = blocks_v_.data() + static_cast<std::size_t>(b) * C_ * M_;
  const std::complex<double>* g = G.data();
  for (int c = 0; c < C_; ++c)
    for (int m = 0; m < M_; ++m) {
      std::complex<double> s = 0.0;
      for (int j = 0; j < M_; ++j) s += g[m + j * M_] * V[c * M_ + j];
      out[m + c * M_] = s;
    }
}

double QuadLogNlp::cached_row_value(const QuadLogRow& row, const double* x) const {
  double v = row.constant;
  if (form_ == BlockForm::kHermitian) {
    v += linear_quad(row, x);
  } else {
    for (const auto& [b, G] : row.quad) v += cached_quad(G, b);
  }
  for (auto [i, a] : row.linear) v += a * x[scalar_index(i)];
  for (auto [i, c] : row.logs) v += c * std::log2(x[scalar_index(i)]);
  return v;
}

void QuadLogNlp::bounds(double* x_lo, double* x_hi, double* g_lo, double* g_hi) const {
  std::copy(x_lo_.begin(), x_lo_.end(), x_lo);
  std::copy(x_hi_.begin(), x_hi_.end(), x_hi);
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    g_lo[r] = rows_[r].lo;
    g_hi[r] = rows_[r].hi;
  }
  for (int b = 0; b < cone_rows_; ++b) {  // psd(W_b) >= 0
    g_lo[rows_.size() + static_cast<std::size_t>(b)] = 0.0;
    g_hi[rows_.size() + static_cast<std::size_t>(b)] = kInf;
  }
}

void QuadLogNlp::start(double* x0) const { std::copy(x0_.begin(), x0_.end(), x0); }

void QuadLogNlp::row_gradient_dense(const QuadLogRow& row, const double* x, double* out) const {
  std::fill(out, out + n_, 0.0);
  for (const auto& [b, G] : row.quad) {
    if (form_ == BlockForm::kHermitian) {  // linear in W
      double c[4];
      trace_coefficients(G, c);
      for (int j = 0; j < 4; ++j) out[block_offset(b) + j] += c[j];
      continue;
    }
    const CMat GV = 2.0 * (G * block_value(x, b));
    for (int c = 0; c < C_; ++c)
      for (int m = 0; m < M_; ++m) {
        const int at = block_offset(b) + c * 2 * M_ + m;
        out[at] += GV(m, c).real();
        out[at + M_] += GV(m, c).imag();
      }
  }
  for (auto [i, a] : row.linear) out[scalar_index(i)] += a;
  for (auto [i, c] : row.logs) out[scalar_index(i)] += c / (x[scalar_index(i)] * kLn2);
}

void QuadLogNlp::grad_f(const double* x, double* grad) { row_gradient_dense(objective_, x, grad); }

void QuadLogNlp::g(const double* x, double* g) {
  if (form_ != BlockForm::kHermitian) load_blocks(x);
  for (std::size_t r = 0; r < rows_.size(); ++r) g[r] = cached_row_value(rows_[r], x);
  for (int b = 0; b < cone_rows_; ++b)
    g[rows_.size() + static_cast<std::size_t>(b)] = cone_value(x + block_offset(b));
}

void QuadLogNlp::jac_structure(std::vector<int>& rows, std::vector<int>& cols) const {
  if (!finalized_) throw std::logic_error("QuadLogNlp: finalize() not called");
  rows = jac_rows_;
  cols = jac_cols_;
}

void QuadLogNlp::jac_values(const double* x, double* values) {
  const bool hermitian = form_ == BlockForm::kHermitian;
  if (!hermitian) load_blocks(x);
  std::vector<std::complex<double>> gv(static_cast<std::size_t>(M_) * C_);
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const QuadLogRow& row = rows_[r];
    int at = row_jac_begin_[r];
    for (const auto& [b, G] : row.quad) {
      if (hermitian) {
        trace_coefficients(G, values + at);
        at += block_size_;
        continue;
      }
      cached_gv(G, b, gv.data());
      for (int c = 0; c < C_; ++c) {
        for (int m = 0; m < M_; ++m)
          values[at + c * 2 * M_ + m] = 2.0 * gv[static_cast<std::size_t>(m + c * M_)].real();
        for (int m = 0; m < M_; ++m)
          values[at + c * 2 * M_ + M_ + m] = 2.0 * gv[static_cast<std::size_t>(m + c * M_)].imag();
      }
      at += block_size_;
    }
    // Scalars in sorted order, linear and log parts merged.
    for (int v : row_scalars_[r]) {
      double d = 0.0;
      for (auto [i, a] : row.linear)
        if (i == v) d += a;
      for (auto [i, c] : row.logs)
        if (i == v) d += c / (x[scalar_index(i)] * kLn2);
      values[at++] = d;
    }
  }
  for (int b = 0; b < cone_rows_; ++b)
    cone_gradient(x + block_offset(b), values + row_jac_begin_[rows_.size() + b]);
}

void QuadLogNlp::hess_structure(std::vector<int>& rows, std::vector<int>& cols) const {
  if (!finalized_) throw std::logic_error("QuadLogNlp: finalize() not called");
  rows = hess_rows_;
  cols = hess_cols_;
}

void QuadLogNlp::hess_values(const double* x, double sigma, const double* lambda, double* values) {
  if (form_ == BlockForm::kHermitian) {  // every row is linear in W but its cone row
    const int triangle = block_size_ * (block_size_ + 1) / 2;  // each block's Hessian entries
    for (int b = 0; b < blocks_; ++b) {
      const double l = lambda[rows_.size() + static_cast<std::size_t>(b)];
      cone_hessian(x + block_offset(b), convex_hessian_ ? std::min(l, 0.0) : l,
                   values + b * triangle);
    }
    log_hessian(x, sigma, lambda, values);
    return;
  }
  std::vector<CMat> H(static_cast<std::size_t>(blocks_), CMat::Zero(M_, M_));
  for (const auto& [b, G] : objective_.quad) H[static_cast<std::size_t>(b)] += sigma * G;
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const double l = lambda[r];
    if (l == 0.0) continue;
    for (const auto& [b, G] : rows_[r].quad) H[static_cast<std::size_t>(b)] += l * G;
  }
  int at = 0;
  for (int b = 0; b < blocks_; ++b) {
    const CMat& Hb = H[static_cast<std::size_t>(b)];
    for (int c = 0; c < C_; ++c)
      for (int i = 0; i < 2 * M_; ++i)
        for (int j = 0; j <= i; ++j) {
          double v;
          if (i < M_) {
            v = 2.0 * Hb(i, j).real();
          } else if (j < M_) {
            v = 2.0 * Hb(i - M_, j).imag();
          } else {
            v = 2.0 * Hb(i - M_, j - M_).real();
          }
          values[at++] = v;
        }
  }
  log_hessian(x, sigma, lambda, values);
}

void QuadLogNlp::log_hessian(const double* x, double sigma, const double* lambda,
                             double* values) const {
  std::vector<double> logc(static_cast<std::size_t>(scalars_), 0.0);
  for (auto [v, c] : objective_.logs) logc[static_cast<std::size_t>(v)] += sigma * c;
  for (std::size_t r = 0; r < rows_.size(); ++r)
    for (auto [v, c] : rows_[r].logs)
      logc[static_cast<std::size_t>(v)] +=
          convex_hessian_ ? std::min(lambda[r] * c, 0.0) : lambda[r] * c;
  for (int v : log_vars_) {
    const double y = x[scalar_index(v)];
    values[log_hess_pos_[static_cast<std::size_t>(v)]] =
        -logc[static_cast<std::size_t>(v)] / (y * y * kLn2);
  }
}

}  // namespace hetuav::nlp

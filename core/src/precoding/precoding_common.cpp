#include "precoding/precoding_common.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>

#include "hetuav/model/random.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/precoding/s2dc.hpp"

namespace hetuav::detail {

WorkerPool& start_pool(int threads) {
  static std::mutex m;
  static std::map<int, std::unique_ptr<WorkerPool>> pools;
  std::lock_guard<std::mutex> lock(m);
  auto& p = pools[threads];
  if (!p) p = std::make_unique<WorkerPool>(threads);
  return *p;
}

std::optional<std::chrono::steady_clock::time_point> deadline_after(
    std::chrono::steady_clock::time_point t0, std::optional<double> ms) {
  if (!ms) return std::nullopt;
  return t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                  std::chrono::duration<double, std::milli>(*ms));
}

PrecodeReport no_served_report(const PrecodingProblem& problem, const std::string& method) {
  PrecodeReport r;
  r.method = method;
  r.status = PrecodeStatus::kNoServedGts;
  r.message = "no UAV serves a GT";
  r.precoders = zero_precoders(problem);
  r.evaluation = evaluate(problem, r.precoders);
  r.trace = {0.0};
  return r;
}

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

double lambda_max(const CMat& V, CMat* eigvec) {
  const CMat W = V * V.adjoint();
  Eigen::SelfAdjointEigenSolver<CMat> es(W);
  const Eigen::Index top = W.rows() - 1;
  if (eigvec) *eigvec = es.eigenvectors().col(top);
  return std::max(0.0, es.eigenvalues()[top]);
}

namespace {

// ||V^H h||^2 for an M x C factor V, without the temporaries of Eigen's product (this runs for
// every node and stream of every iterate and trial point: 5-7 % of a one-threaded S2DC run's
// samples went to Eigen's product V.adjoint() * h and its temporary).
double factor_gain(const CMat& V, const CVec& h) {
  const Eigen::Index M = V.rows();
  double s = 0.0;
  for (Eigen::Index c = 0; c < V.cols(); ++c) {
    double re = 0.0, im = 0.0;  // conj(v_c)^T h
    for (Eigen::Index m = 0; m < M; ++m) {
      const std::complex<double> v = V(m, c), x = h(m);
      re += v.real() * x.real() + v.imag() * x.imag();
      im += v.real() * x.imag() - v.imag() * x.real();
    }
    s += re * re + im * im;
  }
  return s;
}

}  // namespace

StreamGains gains_of_iterate(const PrecodingProblem& np, const Iterate& it) {
  StreamGains g;
  const std::size_t K = it.size();
  g.gt.resize(K);
  g.eve.resize(K);
  for (std::size_t k = 0; k < K; ++k) {
    g.gt[k].reserve(np.channels.gt[k].size());
    g.eve[k].reserve(np.channels.eve[k].size());
    auto stream_gains = [&](const CVec& h) {
      std::vector<double> out;
      out.reserve(it[k].size());
      for (const CMat& V : it[k]) out.push_back(factor_gain(V, h));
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

double penalty_sum(const Iterate& it) {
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

CMat cholesky_factor(const CMat& V) {
  // V^H = Q R (Householder, any rank) gives V V^H = R^H R; L = R^H is lower triangular, and
  // scaling each column by a unit phase (which keeps L L^H) makes its diagonal real >= 0.
  const Eigen::Index M = V.rows();
  CMat Vh = V.adjoint();
  if (Vh.rows() < M) Vh.conservativeResizeLike(CMat::Zero(M, M));
  Eigen::HouseholderQR<CMat> qr(Vh);
  CMat L = qr.matrixQR().topRows(M).triangularView<Eigen::Upper>().toDenseMatrix().adjoint();
  for (Eigen::Index c = 0; c < M; ++c) {
    const double a = std::abs(L(c, c));
    if (a > 0.0) L.col(c) *= std::conj(L(c, c)) / a;
    L(c, c) = a;
  }
  return L;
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
  StreamGains gains;  // of pc, from the first repaired UAV on
  for (std::size_t k = 0; k < pc.size(); ++k) {
    auto violation = [&](const Evaluation& e) {
      return e.uavs[k].max_eve_common_rate - e.uavs[k].min_gt_common_rate;
    };
    if (problem.served[k].empty() || violation(ev) <= kTol) continue;
    // Scaling UAV k's common vector by t scales its common SINR at its GTs and at its Eves by
    // t^2 (the stream is in none of their denominators) and changes nothing else these rates
    // depend on, so the bisection needs no evaluation (40 full evaluations per repaired UAV were
    // most of the time of a 32-UAV request).
    std::vector<double> gt_sinr, eve_sinr;
    for (int i : problem.served[k])
      gt_sinr.push_back(ev.gts[static_cast<std::size_t>(i)].common_sinr);
    for (const EveLinkEval& l : ev.eve_links)
      if (l.uav == static_cast<int>(k)) eve_sinr.push_back(l.common_sinr);
    auto violation_at = [&](double t) {
      double gt_min = std::numeric_limits<double>::infinity(), eve_max = 0.0;
      for (double g : gt_sinr) gt_min = std::min(gt_min, std::log2(1.0 + t * t * g));
      for (double e : eve_sinr) eve_max = std::max(eve_max, std::log2(1.0 + t * t * e));
      return eve_max - gt_min;
    };
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      (violation_at(mid) <= kTol ? lo : hi) = mid;
    }
    pc[k].common *= lo;
    // Only UAV k's stream gains changed (bit for bit what evaluate would compute).
    if (gains.gt.empty()) {
      gains = gains_of(problem, pc);
    } else {
      update_gains(problem, pc, static_cast<int>(k), gains);
    }
    ev = evaluate_gains(problem, gains);
  }
}

Iterate iterate_from(const PrecodingProblem& original, const Precoders& pc, int columns) {
  const int M = original.antennas;
  Iterate it(pc.size());
  Rng rng(0x5344'5243);  // fixed: starts are reproducible
  for (std::size_t k = 0; k < pc.size(); ++k) {
    const double inv = 1.0 / std::sqrt(original.max_power_w[k]);
    auto make = [&](const CVec& p) {
      CMat V = CMat::Zero(M, columns);
      const double n = p.norm() * inv;
      if (n == 0.0) return V;
      V.col(0) = p * inv;
      for (int c = 1; c < columns; ++c)
        for (int m = 0; m < M; ++m)
          V(m, c) = 1e-3 * n * std::complex<double>(rng.normal(), rng.normal());
      return V;
    };
    it[k].push_back(original.served[k].empty() ? CMat(CMat::Zero(M, columns)) : make(pc[k].common));
    for (const auto& p : pc[k].priv) it[k].push_back(make(p));
    project_power(it[k]);
  }
  return it;
}

bool same_beams(const Precoders& a, const Precoders& b, double relative) {
  auto close = [relative](const CVec& x, const CVec& y) {
    return (x - y).norm() <= relative * std::max({x.norm(), y.norm(), 1e-300});
  };
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].priv.size() != b[k].priv.size() || !close(a[k].common, b[k].common)) return false;
    for (std::size_t j = 0; j < a[k].priv.size(); ++j)
      if (!close(a[k].priv[j], b[k].priv[j])) return false;
  }
  return true;
}

std::vector<Start> standard_starts(const PrecodingProblem& problem, const Precoders* warm,
                                   bool slnr, bool mrt, double mrt_common_fraction) {
  std::vector<Start> starts;
  // A start that repeats an earlier one is dropped (it would only repeat its DC iterations).
  auto add = [&](std::string name, Precoders pc) {
    for (const auto& s : starts)
      if (same_beams(s.precoders, pc)) return;
    starts.push_back({std::move(name), std::move(pc)});
  };
  if (warm) {
    Precoders w = *warm;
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
  if (slnr) {
    add("slnr", slnr_beams(problem));
    add("zf", ZfPrecoder::beams(problem));
    if (mrt_common_fraction > 0.0)
      add("zf_common", ZfPrecoder::beams(problem, nullptr, mrt_common_fraction));
  }
  if (mrt) {
    add("mrt", MrtPrecoder::beams(problem, 0.0));
    if (mrt_common_fraction > 0.0)
      add("mrt_common", MrtPrecoder::beams(problem, mrt_common_fraction));
  }
  if (starts.empty()) starts.push_back({"mrt", MrtPrecoder::beams(problem, 0.0)});
  return starts;
}

double Affine::value(const Iterate& it) const {
  double v = c0;
  for (const auto& t : terms)
    v +=
        t.coef * (it[static_cast<std::size_t>(t.k)][static_cast<std::size_t>(t.s)].adjoint() * *t.h)
                     .squaredNorm();
  return v;
}

Affine Affine::without(int k, int s) const {
  Affine a = *this;
  a.terms.erase(std::remove_if(a.terms.begin(), a.terms.end(),
                               [&](const Term& t) { return t.k == k && t.s == s; }),
                a.terms.end());
  return a;
}

namespace {
// Every stream of UAV kk (if it serves anyone) as seen through channel h.
void add_streams(Affine& a, const PrecodingProblem& np, int kk, const CVec& h, int first) {
  const auto ukk = static_cast<std::size_t>(kk);
  if (np.served[ukk].empty()) return;
  for (std::size_t s = static_cast<std::size_t>(first); s < np.served[ukk].size() + 1; ++s)
    a.terms.push_back({kk, static_cast<int>(s), 1.0, &h});
}
}  // namespace

namespace {
// Node x listening to UAV k: 1 + k's private streams + every stream of the other UAVs that cover
// x (channels[k'][x] and coverage[k'][x]); with_common adds k's common stream.
Affine listening(const PrecodingProblem& np, const std::vector<std::vector<CVec>>& channels,
                 const Coverage& cover, int k, int x, bool with_common) {
  Affine a;
  const auto ux = static_cast<std::size_t>(x);
  add_streams(a, np, k, channels[static_cast<std::size_t>(k)][ux], 1);
  for (int kk = 0; kk < np.uavs(); ++kk)
    if (kk != k && cover[static_cast<std::size_t>(kk)][ux])
      add_streams(a, np, kk, channels[static_cast<std::size_t>(kk)][ux], 0);
  if (with_common) a.terms.push_back({k, 0, 1.0, &channels[static_cast<std::size_t>(k)][ux]});
  return a;
}
}  // namespace

Affine RsmaTerms::gt_N(int k, int i) const {
  return listening(np, np.channels.gt, np.gt_coverage, k, i, false);
}

Affine RsmaTerms::gt_B(int k, int i) const {
  return listening(np, np.channels.gt, np.gt_coverage, k, i, true);
}

Affine RsmaTerms::eve_Z(int k, int e) const {
  return listening(np, np.channels.eve, np.eve_coverage, k, e, false);
}

Affine RsmaTerms::eve_U(int k, int e) const {
  return listening(np, np.channels.eve, np.eve_coverage, k, e, true);
}

NlpBuilder::NlpBuilder(const PrecodingProblem& np, const std::vector<std::vector<bool>>& variable,
                       int columns, nlp::BlockForm form, const Iterate* basis, bool totals)
    : np_(np), columns_(columns), form_(form) {
  if (basis && (columns != 1 || form != nlp::BlockForm::kCholesky))
    throw std::logic_error("NlpBuilder: a basis needs rank-one blocks in the Cholesky form");
  block_.resize(variable.size());
  for (std::size_t k = 0; k < variable.size(); ++k)
    for (std::size_t s = 0; s < variable[k].size(); ++s) {
      block_[k].push_back(variable[k][s] ? blocks_++ : -1);
      if (!variable[k][s]) continue;
      CMat U;
      if (basis) {
        const CMat& w = (*basis)[k][s];
        const double norm = w.norm();
        if (norm > 0.0) {
          // A Householder reflector maps w/|w| to r e1 (|r| = 1); its first column times r
          // is w/|w|, and scaling one column by a unit phase keeps it unitary.
          const Eigen::HouseholderQR<CMat> qr(w.col(0) / norm);
          U = qr.householderQ();
          U.col(0) *= qr.matrixQR()(0, 0);
        }
      }
      basis_.push_back(std::move(U));
    }
  total_.assign(variable.size(), -1);
  // T_k's M^2 reals against its streams' (a block holds block_reals()): only where they are at
  // most half the size, so the rows that use T_k pay for its M^2 equality rows; and only for
  // M = 2 (T_k costs one stream's reals there). With M = 4 the population's S2DC took 1.8x as
  // long with them (48 instances: 354 -> 633 ms mean; their 16 equalities are quadratic in the
  // factor forms), with M = 2 0.8x (52 instances: 128 -> 101 ms; docs/bench-precode.md).
  const int M = np.antennas;
  if (totals && M == 2)
    for (std::size_t k = 0; k < variable.size(); ++k)
      if (const auto v = std::count(variable[k].begin(), variable[k].end(), true);
          v >= 2 && v * block_reals() > 2 * M * M) {
        total_[k] = static_cast<int>(scalars_.size());
        for (int e = 0; e < M * M; ++e) scalar(-nlp::kInf, nlp::kInf, 0.0);
      }
}

CMat NlpBuilder::in_block(int b, const CMat& G) const {
  const CMat& U = basis_[static_cast<std::size_t>(b)];
  return U.size() == 0 ? G : CMat(U.adjoint() * G * U);
}

int NlpBuilder::scalar(double lo, double hi, double start) {
  scalars_.push_back({lo, hi, start});
  return static_cast<int>(scalars_.size()) - 1;
}

void NlpBuilder::add_affine(nlp::QuadLogRow& row, const Affine& a, double scale) const {
  // UAVs whose streams enter through T_k: those that appear enter through one channel with one
  // coefficient, and T_k (M^2 reals) minus the streams that do not appear is smaller than they.
  // One pass over the terms (a row of a large swarm has thousands, one loop per UAV over them
  // was most of the time of building a 64-UAV surrogate): per UAV with a total, how many of its
  // variable streams appear, the first, and whether all share its channel and coefficient.
  const std::size_t KT = total_.size();
  const int M = np_.antennas;
  std::vector<int> count(KT, 0);
  std::vector<const Affine::Term*> first(KT, nullptr);
  std::vector<char> uniform(KT, 1);
  for (const auto& t : a.terms) {
    const auto k = static_cast<std::size_t>(t.k);
    if (k >= KT || total_[k] < 0 || block(t.k, t.s) < 0) continue;
    if (!first[k]) first[k] = &t;
    uniform[k] = uniform[k] && t.h == first[k]->h && t.coef == first[k]->coef;
    ++count[k];
  }
  std::vector<bool> through_total(KT, false);
  bool any_total = false;
  for (std::size_t k = 0; k < KT; ++k) {
    if (total_[k] < 0) continue;
    int variables = 0;
    for (int b : block_[k]) variables += b >= 0;
    if (!uniform[k] || count[k] * block_reals() <= M * M + (variables - count[k]) * block_reals())
      continue;
    through_total[k] = any_total = true;
  }
  // Which streams of those UAVs appear (the others are subtracted from T_k).
  std::vector<std::vector<char>> present(KT);
  if (any_total) {
    for (std::size_t k = 0; k < KT; ++k)
      if (through_total[k]) present[k].assign(block_[k].size(), 0);
    for (const auto& t : a.terms) {
      const auto k = static_cast<std::size_t>(t.k);
      if (k < KT && through_total[k] && static_cast<std::size_t>(t.s) < present[k].size())
        present[k][static_cast<std::size_t>(t.s)] = 1;
    }
  }
  for (std::size_t k = 0; k < KT; ++k) {
    if (!through_total[k]) continue;
    const CMat G = (scale * first[k]->coef) * (*first[k]->h * first[k]->h->adjoint());
    std::vector<double> c(static_cast<std::size_t>(M * M));
    nlp::trace_coefficients(G, c.data());
    for (std::size_t e = 0; e < c.size(); ++e)
      if (c[e] != 0.0) row.linear.emplace_back(total_[k] + static_cast<int>(e), c[e]);
    for (std::size_t s = 0; s < block_[k].size(); ++s) {  // minus the streams it lacks
      const int b = block_[k][s];
      if (b < 0) continue;
      if (!present[k][s]) row.quad.emplace_back(b, -in_block(b, G));
    }
  }
  for (const auto& t : a.terms) {
    const int b = block(t.k, t.s);
    if (b < 0 || through_total[static_cast<std::size_t>(t.k)]) continue;
    const CMat& U = basis_[static_cast<std::size_t>(b)];
    if (U.size() == 0) {
      row.quad.emplace_back(b, (scale * t.coef) * (*t.h * t.h->adjoint()));
    } else {
      const CVec g = U.adjoint() * *t.h;  // h^H w = (U^H h)^H z
      row.quad.emplace_back(b, (scale * t.coef) * (g * g.adjoint()));
    }
  }
}

int NlpBuilder::slack(const Affine& X, double xr, double start, bool upper) {
  if (std::none_of(X.terms.begin(), X.terms.end(),
                   [&](const Affine::Term& t) { return block(t.k, t.s) >= 0; }))
    return -1;
  const int y = scalar(1.0 / xr, nlp::kInf, start / xr);  // X >= 1 always
  nlp::QuadLogRow r;                                      // y - X/xr <= 0 (upper) or >= 0
  r.linear.emplace_back(y, 1.0);
  r.constant = -X.c0 / xr;
  add_affine(r, X, -1.0 / xr);
  if (upper) {
    r.hi = 0.0;
  } else {
    r.lo = 0.0;
  }
  rows_.push_back(std::move(r));
  return y;
}

void NlpBuilder::add_log(nlp::QuadLogRow& row, const Affine& X, double xr, double start, bool upper,
                         double coef) {
  const int y = slack(X, xr, start, upper);
  if (y >= 0) row.logs.emplace_back(y, coef);
  row.constant += coef * std::log2(xr);
}

void NlpBuilder::add_tangent(nlp::QuadLogRow& row, const Affine& X, double xl, double kappa) const {
  constexpr double kLn2 = std::numbers::ln2;
  row.constant += kappa * (std::log2(xl) - 1.0 / kLn2 + X.c0 / (xl * kLn2));
  add_affine(row, X, kappa / (xl * kLn2));
}

std::unique_ptr<nlp::QuadLogNlp> NlpBuilder::build(nlp::QuadLogRow objective,
                                                   const Iterate& start) {
  const int M = np_.antennas;
  for (std::size_t k = 0; k < block_.size(); ++k) {
    nlp::QuadLogRow r;  // power: tr T_k or the sum of the streams' traces <= 1
    if (total_[k] >= 0) {
      for (int e = 0; e < M; ++e) r.linear.emplace_back(total_[k] + e, 1.0);
    } else {
      for (int b : block_[k])
        if (b >= 0) r.quad.emplace_back(b, CMat::Identity(M, M));
    }
    if (r.quad.empty() && r.linear.empty()) continue;
    r.hi = 1.0;
    rows_.push_back(std::move(r));
    if (total_[k] < 0) continue;
    // T_k = sum_s W_ks, real by real (its start: the start's streams summed).
    CMat T = CMat::Zero(M, M);
    for (std::size_t s = 0; s < block_[k].size(); ++s)
      if (block_[k][s] >= 0) T += start[k][s] * start[k][s].adjoint();
    std::vector<double> t0(static_cast<std::size_t>(M * M));
    nlp::hermitian_reals(T, t0.data());
    for (int e = 0; e < M * M; ++e) {
      const CMat G = nlp::real_selector(M, e);
      nlp::QuadLogRow t;
      t.linear.emplace_back(total_[k] + e, 1.0);
      for (int b : block_[k])
        if (b >= 0) t.quad.emplace_back(b, -in_block(b, G));
      t.lo = t.hi = 0.0;
      rows_.push_back(std::move(t));
      scalars_[static_cast<std::size_t>(total_[k] + e)].start = t0[static_cast<std::size_t>(e)];
    }
  }
  auto q = std::make_unique<nlp::QuadLogNlp>(M, columns_, blocks_,
                                             static_cast<int>(scalars_.size()), form_);
  for (std::size_t v = 0; v < scalars_.size(); ++v)
    q->set_scalar_bounds(static_cast<int>(v), scalars_[v].lo, scalars_[v].hi);
  q->set_objective(std::move(objective));
  for (auto& r : rows_) q->add_row(std::move(r));
  q->finalize();
  std::vector<CMat> blocks(static_cast<std::size_t>(blocks_));
  for (std::size_t k = 0; k < block_.size(); ++k)
    for (std::size_t s = 0; s < block_[k].size(); ++s)
      if (block_[k][s] >= 0) {
        const CMat& V = start[k][s];
        CMat& B = blocks[static_cast<std::size_t>(block_[k][s])];
        if (form_ != nlp::BlockForm::kCholesky) {
          B = V;
        } else if (columns_ == 1) {  // z = U^H w, its phase turned so that z_0 is real >= 0
          const CMat& U = basis_[static_cast<std::size_t>(block_[k][s])];
          B = U.size() == 0 ? CMat(V.col(0)) : CMat(U.adjoint() * V.col(0));
          const double a = std::abs(B(0, 0));
          if (a > 0.0) B *= std::conj(B(0, 0)) / a;
          B(0, 0) = a;
        } else {
          B = cholesky_factor(V);
        }
      }
  std::vector<double> x0;
  for (const auto& sc : scalars_) x0.push_back(sc.start);
  q->set_start(blocks, x0);
  return q;
}

}  // namespace hetuav::detail

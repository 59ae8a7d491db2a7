// MA27-compatible routines for Ipopt: a sparse pivoting LDL^T with a dense
// Bunch-Kaufman fallback (see sparse_ldlt.hpp).
//
// Storage inside Ipopt's arrays (sizes requested by analyse()):
//   a[0, nz)                    the triplet values Ipopt wrote (kept intact)
//   a[nz, nz + n*n)             the matrix, then its factor: sparse: entry (i,
//   j) at
//                               max(i,j) + min(i,j) n, the L columns scaled in
//                               place; dense: LAPACK's column-major lower
//                               triangle
//   a[nz + n*n, nz + 2 n*n)     sparse: the dense tail (below), column-major t
//   x t a[nz + 2 n*n, ... + 64 n)   LAPACK workspace (sparse: also a pivot's L
//   values while it updates) iw[0] = nz, iw[1] = n, iw[2] = method (0 dense, 1
//   sparse), iw[3] = pivot steps T, iw[4] = tail order t, then
//     dense: the Bunch-Kaufman pivots (n);
//     sparse: per step its pivot nodes (p, q; q = -1 for 1x1, -2 for the tail)
//     (2n), the offsets of each step's node list (n + 1), the tail's
//     Bunch-Kaufman pivots (n), the lists (a pivot's neighbours; the tail's
//     nodes; at most n (n - 1) / 2 + n).
// The tail: once the remaining nodes are nearly a clique, their Schur
// complement is gathered and factorised by Bunch-Kaufman (BLAS instead of
// scalar updates).
#include "sparse_ldlt.hpp"

#include <HSLLoader.h>

#include <algorithm>
#include <bit>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <vector>

extern "C" {
void dsytrf_(const char* uplo, const int* n, double* a, const int* lda, int* ipiv, double* work,
             const int* lwork, int* info);
void dsytrs_(const char* uplo, const int* n, const int* nrhs, const double* a, const int* lda,
             const int* ipiv, double* b, const int* ldb, int* info);
}

namespace hetuav::nlp {
namespace sparse_ldlt_detail {
namespace {

constexpr int kWorkPerRow = 64;  // dsytrf block size bound
constexpr int kHeader = 5;
constexpr int kDenseMethod = 0, kSparseMethod = 1;

// Where the sparse factorisation keeps its steps in iw (the storage comment above): per step its
// pivot nodes, the offsets of each step's node list, the tail's Bunch-Kaufman pivots, the lists.
// Int is int (writing them) or const int (reading them back).
template <class Int>
struct SparseSteps {
  Int* piv;
  Int* off;
  Int* tail_ipiv;
  Int* list;
  SparseSteps(Int* iw, int order)
      : piv(iw + kHeader),
        off(piv + 2 * order),
        tail_ipiv(off + order + 1),
        list(tail_ipiv + order) {}
};
/// MA27's pivot threshold u when Ipopt passes none (Ipopt's default
/// ma27_pivtol).
constexpr double kDefaultPivotThreshold = 1e-8;
/// kAuto factorises sparsely when the triplets cover at most this share of the
/// lower triangle.
constexpr double kSparseDensity = 0.15;
/// ... and always above this order (a dense pattern there soon reaches the dense tail anyway;
/// whole-matrix Bunch-Kaufman of orders up to kSparseLdltMaxOrder would cost up to 1500^3 / 3).
constexpr int kDenseMaxAutoOrder = 400;
/// The sparse factorisation hands the remaining nodes to Bunch-Kaufman once
/// there are at least kTailMinOrder of them and every one is adjacent to at
/// least kTailMinDensity of the others.
constexpr int kTailMinOrder = 16;
constexpr double kTailMinDensity = 0.5;
/// Rejected candidate pivots per step before the remaining nodes go to the tail (bounds the
/// cost of the search).
constexpr int kMaxRejectionsPerStep = 16;

long long real_space(long long n, long long nz) { return nz + 2 * n * n + kWorkPerRow * n; }
long long int_space(long long n) { return kHeader + 4 * n + 1 + n * (n - 1) / 2 + n; }

// Eigenvalue signs of the symmetric 2x2 block [[a, b], [b, c]]: (negative,
// zero) counts. From the determinant and the trace, not from the eigenvalues
// themselves: where |a| >> |c| the small eigenvalue mean - radius is a
// difference of two nearly equal numbers and can come out 0 or of the wrong
// sign (a block [[1e8, 1], [1, 0]] has eigenvalues 1e8 and -1e-8), which miscounts
// the inertia Ipopt's step acceptance rests on. |det| <= tiny counts one zero.
void block_inertia(double a, double b, double c, double tiny, int& neg, int& zero) {
  const double det = a * c - b * b;
  const double trace = a + c;
  if (std::abs(det) <= tiny) {  // one eigenvalue ~0, the other ~trace
    ++zero;
    if (std::abs(trace) <= tiny)
      ++zero;
    else if (trace < 0.0)
      ++neg;
  } else if (det < 0.0) {
    ++neg;  // one of each sign
  } else if (trace < 0.0) {
    neg += 2;  // same sign, the trace's
  }
}

// Symmetric entry (i, j) of the n x n array holding the lower triangle by
// original index.
inline std::size_t sym(int i, int j, int n) {
  return i >= j ? static_cast<std::size_t>(i) + static_cast<std::size_t>(j) * n
                : static_cast<std::size_t>(j) + static_cast<std::size_t>(i) * n;
}

// Sums the triplets into f (n x n; zeroed first unless `zeroed`): entry (i, j) at sym(i, j).
void scatter(int order, int nz, const int* irn, const int* icn, const double* vals, double* f,
             bool zeroed = false) {
  if (!zeroed) std::fill(f, f + static_cast<std::size_t>(order) * order, 0.0);
  for (int e = 0; e < nz; ++e) {
    const int i = irn[e] - 1, j = icn[e] - 1;
    if (i < 0 || i >= order || j < 0 || j >= order) continue;
    f[sym(i, j, order)] += vals[e];
  }
}

// Inertia of a Bunch-Kaufman factor (dsytrf, lower) of order t with leading
// dimension t. Only (numerically) exact zero pivots count as singular, as in
// MUMPS: barrier terms make max|a_ij| huge near bounds, so a relative threshold
// would call regularised systems singular.
void bk_inertia(const double* T, int t, const int* ipiv, double tiny, int& neg, int& zero) {
  for (int k = 0; k < t;) {
    const double d = T[static_cast<std::size_t>(k) * (t + 1)];
    if (ipiv[k] > 0 || k + 1 == t) {
      if (std::abs(d) <= tiny)
        ++zero;
      else if (d < 0.0)
        ++neg;
      ++k;
    } else {
      const double b = T[static_cast<std::size_t>(k) * (t + 1) + 1];
      const double c = T[static_cast<std::size_t>(k + 1) * (t + 1)];
      block_inertia(d, b, c, tiny, neg, zero);
      k += 2;
    }
  }
}

// Bitset rows of the elimination graph.
class Graph {
 public:
  // Rows in `bits` (cleared and sized here: a buffer the caller keeps across calls).
  Graph(int n, std::vector<std::uint64_t>& bits) : words_((n + 63) / 64), bits_(bits) {
    bits_.assign(static_cast<std::size_t>(n) * words_, 0);
  }
  std::uint64_t* row(int i) { return bits_.data() + static_cast<std::size_t>(i) * words_; }
  void set(int i, int j) { row(i)[j / 64] |= std::uint64_t{1} << (j % 64); }
  void clear(int i, int j) { row(i)[j / 64] &= ~(std::uint64_t{1} << (j % 64)); }
  int degree(int i) {
    int d = 0;
    const std::uint64_t* r = row(i);
    for (int w = 0; w < words_; ++w) d += std::popcount(r[w]);
    return d;
  }
  // Appends the members of `r` to out.
  void members(const std::uint64_t* r, int* out, int& len) const {
    for (int w = 0; w < words_; ++w)
      for (std::uint64_t b = r[w]; b != 0; b &= b - 1) out[len++] = w * 64 + std::countr_zero(b);
  }
  void unite(int i, const std::uint64_t* r) {
    std::uint64_t* d = row(i);
    for (int w = 0; w < words_; ++w) d[w] |= r[w];
  }
  int words() const { return words_; }

 private:
  int words_;
  std::vector<std::uint64_t>& bits_;
};

// Per-thread work arrays of sparse_ldlt, kept across calls: Ipopt factorises at every iteration,
// and these were allocated anew each time (the graph alone is order^2 / 8 bytes: 128 kB at order
// 1000). The routines stay re-entrant: each thread has its own.
struct SparseScratch {
  std::vector<std::uint64_t> graph, merged;
  std::vector<int> degree, rejected, head, next, prev;
};
SparseScratch& sparse_scratch() {
  thread_local SparseScratch s;
  return s;
}

// Minimum-degree buckets: the remaining nodes by degree in doubly linked lists (O(1) moves);
// the search starts at a lower bound of the least degree.
class DegreeBuckets {
 public:
  DegreeBuckets(int order, Graph& g, SparseScratch& s)
      : order_(order), degree_(s.degree), head_(s.head), next_(s.next), prev_(s.prev) {
    const auto un = static_cast<std::size_t>(order);
    degree_.assign(un, 0);
    head_.assign(un + 1, -1);
    next_.assign(un, -1);
    prev_.assign(un, -1);
    min_degree_ = order;
    for (int i = 0; i < order; ++i) {
      degree_[at(i)] = g.degree(i);
      min_degree_ = std::min(min_degree_, degree_[at(i)]);
    }
    for (int i = order - 1; i >= 0; --i) link(i);  // lowest index first within a bucket
  }
  // The least degree of a remaining node (order when none remains).
  int min_degree() {
    while (min_degree_ < order_ && head_[at(min_degree_)] < 0) ++min_degree_;
    return min_degree_;
  }
  int first(int d) const { return head_[at(d)]; }
  int next(int i) const { return next_[at(i)]; }
  void remove(int i) { unlink(i); }
  // Node i's degree changed to d.
  void update(int i, int d) {
    unlink(i);
    degree_[at(i)] = d;
    min_degree_ = std::min(min_degree_, d);
    link(i);
  }

 private:
  static std::size_t at(int i) { return static_cast<std::size_t>(i); }
  void link(int i) {
    const int h = head_[at(degree_[at(i)])];
    next_[at(i)] = h;
    prev_[at(i)] = -1;
    if (h >= 0) prev_[at(h)] = i;
    head_[at(degree_[at(i)])] = i;
  }
  void unlink(int i) {
    const int p = prev_[at(i)], q = next_[at(i)];
    if (p >= 0)
      next_[at(p)] = q;
    else
      head_[at(degree_[at(i)])] = q;
    if (q >= 0) prev_[at(q)] = p;
  }

  int order_;
  int min_degree_;
  std::vector<int>& degree_;
  std::vector<int>& head_;
  std::vector<int>& next_;
  std::vector<int>& prev_;
};

// Right-looking LDL^T over the pattern with pivots chosen on the fly (see sparse_ldlt.hpp);
// nodes it cannot pivot end in the dense tail.
class SparseLdlt {
 public:
  SparseLdlt(int order, int nz, const int* irn, const int* icn, double* f, double* tail,
             double* work, int* iw, double u)
      : order_(order),
        f_(f),
        tail_(tail),
        work_(work),
        iw_(iw),
        u_(u),
        scratch_(sparse_scratch()),
        g_(order, scratch_.graph),
        layout_(iw, order) {
    for (int e = 0; e < nz; ++e) {
      const int i = irn[e] - 1, j = icn[e] - 1;
      if (i == j || i < 0 || i >= order || j < 0 || j >= order || at(i, j) == 0.0) continue;
      g_.set(i, j);
      g_.set(j, i);
    }
  }

  // Factorises; counts the negative and zero eigenvalues. Returns false only on a LAPACK
  // argument error (the caller then factorises densely).
  bool run(int& neg, int& zero) {
    DegreeBuckets buckets(order_, g_, scratch_);
    // rejected[i] == step: i failed this step's pivot tests.
    scratch_.rejected.assign(static_cast<std::size_t>(order_), -1);
    scratch_.merged.assign(static_cast<std::size_t>(g_.words()), 0);
    layout_.off[0] = 0;
    neg = 0;
    zero = 0;
    iw_[4] = 0;
    // No acceptable pivot among the candidates: the remaining Schur complement (exact: every
    // update is applied) goes to the tail, where Bunch-Kaufman pivots it and judges its rank.
    bool stuck = false;
    while (eliminated_ < order_) {
      const int remaining = order_ - eliminated_;
      const int min_degree = buckets.min_degree();
      if (stuck ||
          (remaining >= kTailMinOrder && min_degree >= kTailMinDensity * (remaining - 1))) {
        if (!factor_tail(buckets, neg, zero)) return false;
        break;
      }
      Pivot p;
      if (!choose_pivot(buckets, p)) {
        stuck = true;
        continue;
      }
      eliminate(buckets, p, neg);
    }
    iw_[3] = steps_;
    return true;
  }

 private:
  struct Pivot {
    int k = -1;
    int r = -1;  // the 2x2 pivot's second node
    bool two = false;
  };

  double& at(int i, int j) { return f_[sym(i, j, order_)]; }

  // The tail: gathers the remaining Schur complement and factorises it by Bunch-Kaufman.
  bool factor_tail(DegreeBuckets& b, int& neg, int& zero) {
    int* R = layout_.list + layout_.off[steps_];
    int t = 0;
    for (int d = b.min_degree(); d < order_; ++d)
      for (int i = b.first(d); i >= 0; i = b.next(i)) R[t++] = i;
    std::sort(R, R + t);
    double amax = 0.0;
    for (int y = 0; y < t; ++y)
      for (int x = y; x < t; ++x) {
        const double v = at(R[x], R[y]);
        tail_[static_cast<std::size_t>(x) + static_cast<std::size_t>(y) * t] = v;
        amax = std::max(amax, std::abs(v));
      }
    const int lwork = kWorkPerRow * t;
    int lapack_info = 0;
    dsytrf_("L", &t, tail_, &t, layout_.tail_ipiv, work_, &lwork, &lapack_info);
    if (lapack_info < 0) return false;
    bk_inertia(tail_, t, layout_.tail_ipiv, amax * 1e-300, neg, zero);
    layout_.piv[2 * steps_] = -1;
    layout_.piv[2 * steps_ + 1] = -2;
    layout_.off[steps_ + 1] = layout_.off[steps_] + t;
    ++steps_;
    iw_[4] = t;
    return true;
  }

  // The remaining node of least degree that passes MA27's 1x1 test, else with its largest
  // off-diagonal neighbour MA27's 2x2 test; false when none does within the rejection budget.
  bool choose_pivot(DegreeBuckets& buckets, Pivot& p) {
    std::vector<int>& rejected = scratch_.rejected;
    for (int tries = 0; tries <= kMaxRejectionsPerStep; ++tries) {
      p = Pivot{};
      for (int d = buckets.min_degree(); d < order_ && p.k < 0; ++d)
        for (int i = buckets.first(d); i >= 0; i = buckets.next(i))
          if (rejected[static_cast<std::size_t>(i)] != steps_) {
            p.k = i;
            break;
          }
      if (p.k < 0) return false;
      if (passes_1x1(p)) return true;
      if (p.r >= 0 && passes_2x2(p)) {
        p.two = true;
        return true;
      }
      rejected[static_cast<std::size_t>(p.k)] = steps_;
    }
    return false;
  }

  // |a_kk| >= u max_i |a_ik|; sets p.r to k's largest off-diagonal neighbour.
  bool passes_1x1(Pivot& p) {
    double cm = 0.0;
    const std::uint64_t* rk = g_.row(p.k);
    for (int w = 0; w < g_.words(); ++w)
      for (std::uint64_t b = rk[w]; b != 0; b &= b - 1) {
        const int i = w * 64 + std::countr_zero(b);
        const double v = std::abs(at(i, p.k));
        if (v > cm) {
          cm = v;
          p.r = i;
        }
      }
    const double d = at(p.k, p.k);
    return d != 0.0 && std::abs(d) >= u_ * cm;
  }

  // MA27's 2x2 test on the block of k and r against their other column entries.
  bool passes_2x2(const Pivot& p) {
    const int k = p.k, r = p.r;
    double cmk = 0.0, cmr = 0.0;
    const std::uint64_t* rk = g_.row(k);
    for (int w = 0; w < g_.words(); ++w) {
      for (std::uint64_t b = rk[w]; b != 0; b &= b - 1) {
        const int i = w * 64 + std::countr_zero(b);
        if (i != r) cmk = std::max(cmk, std::abs(at(i, k)));
      }
      for (std::uint64_t b = g_.row(r)[w]; b != 0; b &= b - 1) {
        const int i = w * 64 + std::countr_zero(b);
        if (i != k) cmr = std::max(cmr, std::abs(at(i, r)));
      }
    }
    const double a = at(k, k), bb = at(r, k), c = at(r, r);
    const double det = a * c - bb * bb;
    return det != 0.0 && std::isfinite(det) &&
           std::abs(c) * cmk + std::abs(bb) * cmr <= std::abs(det) / u_ &&
           std::abs(bb) * cmk + std::abs(a) * cmr <= std::abs(det) / u_;
  }

  // One elimination step: the pivot's column below it, the Schur update of its neighbours, the
  // elimination graph (the neighbours become a clique; the pivots leave).
  void eliminate(DegreeBuckets& buckets, const Pivot& p, int& neg) {
    const int k = p.k, r = p.r;
    const bool two = p.two;
    std::vector<std::uint64_t>& merged = scratch_.merged;
    const std::uint64_t* rk = g_.row(k);
    for (int w = 0; w < g_.words(); ++w)
      merged[static_cast<std::size_t>(w)] = rk[w] | (two ? g_.row(r)[w] : 0);
    if (two) {
      merged[static_cast<std::size_t>(k / 64)] &= ~(std::uint64_t{1} << (k % 64));
      merged[static_cast<std::size_t>(r / 64)] &= ~(std::uint64_t{1} << (r % 64));
    }
    int* S = layout_.list + layout_.off[steps_];
    int s = 0;
    g_.members(merged.data(), S, s);
    if (two)
      update_2x2(k, r, S, s, neg);
    else
      update_1x1(k, S, s, neg);
    for (int x = 0; x < s; ++x) {
      const int i = S[x];
      g_.unite(i, merged.data());
      g_.clear(i, i);
      g_.clear(i, k);
      if (two) g_.clear(i, r);
      buckets.update(i, g_.degree(i));
    }
    buckets.remove(k);
    if (two) buckets.remove(r);
    layout_.piv[2 * steps_] = k;
    layout_.piv[2 * steps_ + 1] = two ? r : -1;
    eliminated_ += two ? 2 : 1;
    layout_.off[steps_ + 1] = layout_.off[steps_] + s;
    ++steps_;
  }

  void update_1x1(int k, const int* S, int s, int& neg) {
    double* lp = work_;
    const double d = at(k, k);
    for (int x = 0; x < s; ++x) lp[x] = at(S[x], k) / d;
    // S is ascending, so (S[x], S[y]) with x >= y is stored at S[x] + S[y] n.
    for (int y = 0; y < s; ++y) {
      double* col = f_ + static_cast<std::size_t>(S[y]) * order_;
      const double cy = at(S[y], k);
      for (int x = y; x < s; ++x) col[S[x]] -= lp[x] * cy;
    }
    for (int x = 0; x < s; ++x) at(S[x], k) = lp[x];
    if (d < 0.0) ++neg;
  }

  void update_2x2(int k, int r, const int* S, int s, int& neg) {
    double* lp = work_;
    double* lq = work_ + order_;
    const double a = at(k, k), bb = at(r, k), c = at(r, r);
    const double det = a * c - bb * bb;
    const double e11 = c / det, e12 = -bb / det, e22 = a / det;
    for (int x = 0; x < s; ++x) {
      const double pk = at(S[x], k), qr = at(S[x], r);
      lp[x] = pk * e11 + qr * e12;
      lq[x] = pk * e12 + qr * e22;
    }
    for (int y = 0; y < s; ++y) {
      double* col = f_ + static_cast<std::size_t>(S[y]) * order_;
      const double cy = at(S[y], k), dy = at(S[y], r);
      for (int x = y; x < s; ++x) col[S[x]] -= lp[x] * cy + lq[x] * dy;
    }
    for (int x = 0; x < s; ++x) {
      at(S[x], k) = lp[x];
      at(S[x], r) = lq[x];
    }
    int zero = 0;  // a pivot that passed the 2x2 test is regular
    block_inertia(a, bb, c, 0.0, neg, zero);
  }

  const int order_;
  double* f_;
  double* tail_;
  double* work_;
  int* iw_;
  const double u_;
  SparseScratch& scratch_;
  Graph g_;
  const SparseSteps<int> layout_;
  int steps_ = 0;
  int eliminated_ = 0;
};

// Right-looking LDL^T over the pattern with pivots chosen on the fly (see sparse_ldlt.hpp);
// nodes it cannot pivot end in the dense tail. Returns false only on a LAPACK argument error
// (the caller then factorises densely).
bool sparse_ldlt(int order, int nz, const int* irn, const int* icn, const double* vals, double* f,
                 double* tail, double* work, int* iw, double u, int& neg, int& zero, bool zeroed) {
  scatter(order, nz, irn, icn, vals, f, zeroed);
  return SparseLdlt(order, nz, irn, icn, f, tail, work, iw, u).run(neg, zero);
}

// Zeroes every entry of f that the sparse factorisation recorded in iw wrote (its steps' pivot
// blocks, their columns and the Schur updates among their neighbours; the tail's block): after
// it f is all zeros again, at the cost of the factorisation's own updates instead of an n x n
// fill (8 MB per factorisation at order 1000, 8 % of an expert-motion scale-8 run).
void zero_touched(double* f, const int* iw, int order) {
  const int steps = iw[3];
  const SparseSteps<const int> layout(iw, order);
  const int* piv = layout.piv;
  const int* off = layout.off;
  const int* list = layout.list;
  auto at = [&](int i, int j) -> double& { return f[sym(i, j, order)]; };
  for (int t = 0; t < steps; ++t) {
    const int p = piv[2 * t], q = piv[2 * t + 1];
    const int* S = list + off[t];
    const int s = off[t + 1] - off[t];
    for (int x = 0; x < s; ++x)
      for (int y = 0; y <= x; ++y) at(S[x], S[y]) = 0.0;
    if (q == -2) continue;  // the tail: S is its node list
    at(p, p) = 0.0;
    for (int x = 0; x < s; ++x) at(S[x], p) = 0.0;
    if (q >= 0) {
      at(q, q) = 0.0;
      at(q, p) = 0.0;
      for (int x = 0; x < s; ++x) at(S[x], q) = 0.0;
    }
  }
}

// ikeep[0] after a sparse factorisation: f holds only what zero_touched clears. analyse() (which
// Ipopt calls before every new pair of a and iw arrays) resets it.
constexpr int kCleanMark = 0x4b4b5431;

// Bunch-Kaufman on the dense lower triangle; returns false on a LAPACK argument
// error.
bool dense_ldlt(int* n, int nz, const int* irn, const int* icn, const double* vals, double* f,
                int* iw, int& neg, int& zero) {
  const int order = *n;
  const std::size_t nn = static_cast<std::size_t>(order) * static_cast<std::size_t>(order);
  scatter(order, nz, irn, icn, vals, f);
  double amax = 0.0;
  for (std::size_t k = 0; k < nn; ++k) amax = std::max(amax, std::abs(f[k]));
  int* ipiv = iw + kHeader;
  const int lwork = kWorkPerRow * order;
  int lapack_info = 0;
  if (order > 0) dsytrf_("L", n, f, n, ipiv, f + 2 * nn, &lwork, &lapack_info);
  if (lapack_info < 0) return false;
  neg = 0;
  zero = 0;
  bk_inertia(f, order, ipiv, amax * 1e-300, neg, zero);
  return true;
}

}  // namespace

Method method_used(const int* iw) {
  return iw[2] == kSparseMethod ? Method::kSparse : Method::kDense;
}

int tail_order(const int* iw) { return iw[2] == kSparseMethod ? iw[4] : 0; }

void analyse(int* n, int* nz, const int* irn, const int* icn, int*, int*, int* ikeep, int*,
             int* nsteps, int* iflag, int*, double*, int* info, double* ops) {
  std::fill(info, info + 20, 0);
  if (ikeep && *n > 0) ikeep[0] = 0;  // the next a array's contents are unknown
  const int order = *n;
  for (int e = 0; e < *nz; ++e) {
    if (irn[e] < 1 || irn[e] > order || icn[e] < 1 || icn[e] > order) {
      info[0] = 1;  // out-of-range index (MA27's warning; Ipopt treats it as fatal)
      info[1] = e + 1;
    }
  }
  info[4] = static_cast<int>(real_space(order, *nz));  // NRLNEC
  info[5] = static_cast<int>(int_space(order));        // NIRNEC
  *nsteps = 1;
  *iflag = info[0];
  *ops = static_cast<double>(order) * order * order / 3.0;
}

void factorise_with(Method method, int* n, int* nz, const int* irn, const int* icn, double* a,
                    int* la, int* iw, int* liw, double* cntl, int* info, int* ikeep) {
  std::fill(info, info + 20, 0);
  const int order = *n;
  const long long need = real_space(order, *nz);
  if (static_cast<long long>(*liw) < int_space(order)) {
    info[0] = -3;
    info[1] = static_cast<int>(int_space(order));
    return;
  }
  if (static_cast<long long>(*la) < need) {
    info[0] = -4;
    info[1] = static_cast<int>(need);
    return;
  }
  double* f = a + *nz;
  const std::size_t nn = static_cast<std::size_t>(order) * static_cast<std::size_t>(order);
  // After a sparse factorisation of this pattern in these arrays, f is cleared entry by entry.
  const bool zeroed = ikeep && order > 0 && ikeep[0] == kCleanMark && iw[0] == *nz &&
                      iw[1] == order && iw[2] == kSparseMethod;
  if (zeroed) zero_touched(f, iw, order);
  if (ikeep && order > 0) ikeep[0] = 0;
  iw[0] = *nz;
  iw[1] = order;
  iw[3] = 0;
  if (method == Method::kAuto) {
    const double triangle = 0.5 * static_cast<double>(order) * (order + 1);
    method = order > kDenseMaxAutoOrder || *nz <= kSparseDensity * triangle ? Method::kSparse
                                                                            : Method::kDense;
  }
  const double u = cntl && cntl[0] > 0.0 ? std::min(cntl[0], 0.5) : kDefaultPivotThreshold;
  int neg = 0, zero = 0;
  if (method == Method::kSparse &&
      sparse_ldlt(order, *nz, irn, icn, a, f, f + nn, f + 2 * nn, iw, u, neg, zero, zeroed)) {
    iw[2] = kSparseMethod;
    if (ikeep && order > 0) ikeep[0] = kCleanMark;
  } else {
    iw[2] = kDenseMethod;
    if (!dense_ldlt(n, *nz, irn, icn, a, f, iw, neg, zero)) {
      info[0] = -5;  // cannot happen with valid arguments; Ipopt treats it as singular
      return;
    }
  }
  info[14] = neg;  // INFO(15): negative eigenvalues
  if (zero > 0) {
    info[0] = 3;  // rank deficient: INFO(2) = rank
    info[1] = order - zero;
  }
}

void factorise(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw,
               int* liw, int* ikeep, int*, int* maxfrt, int*, int*, double* cntl, int* info) {
  factorise_with(Method::kAuto, n, nz, irn, icn, a, la, iw, liw, cntl, info, ikeep);
  *maxfrt = std::max(*n, 1);
}

void solve(int* n, double* a, int*, int* iw, int*, double* w, int*, double* rhs, int*, int*, int*,
           double*) {
  const int order = *n;
  if (order <= 0) return;
  const double* f = a + iw[0];
  if (iw[2] == kSparseMethod) {
    const int steps = iw[3];
    const SparseSteps<const int> layout(iw, order);
    const int* piv = layout.piv;
    const int* off = layout.off;
    const int* tail_ipiv = layout.tail_ipiv;
    const int* list = layout.list;
    const double* tail = f + static_cast<std::size_t>(order) * order;
    auto at = [&](int i, int j) { return f[sym(i, j, order)]; };
    for (int t = 0; t < steps; ++t) {  // L^-1
      const int p = piv[2 * t], q = piv[2 * t + 1];
      if (q == -2) continue;
      const double bp = rhs[p], bq = q >= 0 ? rhs[q] : 0.0;
      for (int x = off[t]; x < off[t + 1]; ++x) {
        const int i = list[x];
        rhs[i] -= at(i, p) * bp + (q >= 0 ? at(i, q) * bq : 0.0);
      }
    }
    for (int t = 0; t < steps; ++t) {  // D^-1 (the tail: its whole solve)
      const int p = piv[2 * t], q = piv[2 * t + 1];
      if (q == -2) {
        const int* R = list + off[t];
        int size = off[t + 1] - off[t];
        for (int x = 0; x < size; ++x) w[x] = rhs[R[x]];
        const int one = 1;
        int lapack_info = 0;
        dsytrs_("L", &size, &one, tail, &size, tail_ipiv, w, &size, &lapack_info);
        for (int x = 0; x < size; ++x) rhs[R[x]] = w[x];
      } else if (q < 0) {
        rhs[p] /= at(p, p);
      } else {
        const double aa = at(p, p), b = at(q, p), c = at(q, q);
        const double det = aa * c - b * b;
        const double xp = rhs[p], xq = rhs[q];
        rhs[p] = (c * xp - b * xq) / det;
        rhs[q] = (aa * xq - b * xp) / det;
      }
    }
    for (int t = steps - 1; t >= 0; --t) {  // L^-T
      const int p = piv[2 * t], q = piv[2 * t + 1];
      if (q == -2) continue;
      double sp = 0.0, sq = 0.0;
      for (int x = off[t]; x < off[t + 1]; ++x) {
        const int i = list[x];
        sp += at(i, p) * rhs[i];
        if (q >= 0) sq += at(i, q) * rhs[i];
      }
      rhs[p] -= sp;
      if (q >= 0) rhs[q] -= sq;
    }
    return;
  }
  const int one = 1;
  int lapack_info = 0;
  dsytrs_("L", n, &one, f, n, iw + kHeader, rhs, n, &lapack_info);
}

void initialise(int* icntl, double* cntl) {
  std::fill(icntl, icntl + 30, 0);
  std::fill(cntl, cntl + 5, 0.0);
}

}  // namespace sparse_ldlt_detail

void install_sparse_ldlt_solver() {
  static std::once_flag once;
  std::call_once(once, [] {
    LSL_setMA27(&sparse_ldlt_detail::analyse, &sparse_ldlt_detail::factorise,
                &sparse_ldlt_detail::solve, &sparse_ldlt_detail::initialise);
  });
}

}  // namespace hetuav::nlp

// Dense MA27-compatible routines for Ipopt (see dense_kkt.hpp).
//
// Storage inside Ipopt's arrays (sizes requested by analyse()):
//   a[0, nz)                    the triplet values Ipopt wrote (kept intact)
//   a[nz, nz + n*n)             the dense lower triangle, column-major, then its LDL^T factor
//   a[nz + n*n, ... + 64 n)     LAPACK workspace
//   iw[0] = nz, iw[1] = n, iw[2, 2 + n) the Bunch-Kaufman pivots
#include "dense_kkt.hpp"

#include <HSLLoader.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <mutex>

extern "C" {
void dsytrf_(const char* uplo, const int* n, double* a, const int* lda, int* ipiv, double* work,
             const int* lwork, int* info);
void dsytrs_(const char* uplo, const int* n, const int* nrhs, const double* a, const int* lda,
             const int* ipiv, double* b, const int* ldb, int* info);
}

namespace hetuav::nlp {
namespace dense_kkt_detail {
namespace {

constexpr int kWorkPerRow = 64;  // dsytrf block size bound
constexpr int kHeader = 2;

long long real_space(long long n, long long nz) { return nz + n * n + kWorkPerRow * n; }

// Eigenvalue signs of the symmetric 2x2 block [[a, b], [b, c]]: (negative, zero) counts.
void block_inertia(double a, double b, double c, double tiny, int& neg, int& zero) {
  const double mean = 0.5 * (a + c);
  const double radius = std::hypot(0.5 * (a - c), b);
  for (const double lambda : {mean - radius, mean + radius}) {
    if (std::abs(lambda) <= tiny)
      ++zero;
    else if (lambda < 0.0)
      ++neg;
  }
}

}  // namespace

void analyse(int* n, int* nz, const int* irn, const int* icn, int*, int*, int*, int*, int* nsteps,
             int* iflag, int*, double*, int* info, double* ops) {
  std::fill(info, info + 20, 0);
  const int order = *n;
  for (int e = 0; e < *nz; ++e) {
    if (irn[e] < 1 || irn[e] > order || icn[e] < 1 || icn[e] > order) {
      info[0] = 1;  // out-of-range index (MA27's warning; Ipopt treats it as fatal)
      info[1] = e + 1;
    }
  }
  info[4] = static_cast<int>(real_space(order, *nz));  // NRLNEC
  info[5] = order + kHeader;                           // NIRNEC
  *nsteps = 1;
  *iflag = info[0];
  *ops = static_cast<double>(order) * order * order / 3.0;
}

void factorise(int* n, int* nz, const int* irn, const int* icn, double* a, int* la, int* iw,
               int* liw, int*, int*, int* maxfrt, int*, int*, double*, int* info) {
  std::fill(info, info + 20, 0);
  const int order = *n;
  const long long need = real_space(order, *nz);
  if (*liw < order + kHeader) {
    info[0] = -3;
    info[1] = order + kHeader;
    return;
  }
  if (static_cast<long long>(*la) < need) {
    info[0] = -4;
    info[1] = static_cast<int>(need);
    return;
  }
  double* f = a + *nz;
  const std::size_t nn = static_cast<std::size_t>(order) * static_cast<std::size_t>(order);
  std::fill(f, f + nn, 0.0);
  double amax = 0.0;
  for (int e = 0; e < *nz; ++e) {
    const int i = irn[e] - 1, j = icn[e] - 1;
    if (i < 0 || i >= order || j < 0 || j >= order) continue;
    const int r = std::max(i, j), c = std::min(i, j);
    f[static_cast<std::size_t>(r) + static_cast<std::size_t>(c) * order] += a[e];
  }
  for (std::size_t k = 0; k < nn; ++k) amax = std::max(amax, std::abs(f[k]));
  iw[0] = *nz;
  iw[1] = order;
  int* ipiv = iw + kHeader;
  const int lwork = kWorkPerRow * order;
  int lapack_info = 0;
  if (order > 0) dsytrf_("L", n, f, n, ipiv, f + nn, &lwork, &lapack_info);
  if (lapack_info < 0) {
    info[0] = -5;  // cannot happen with valid arguments; Ipopt treats it as singular
    return;
  }
  // Only (numerically) exact zero pivots count as singular, as in MUMPS: barrier terms make
  // max|a_ij| huge near bounds, so a relative threshold would call regularised systems singular.
  const double tiny = amax * 1e-300;
  int neg = 0, zero = 0;
  for (int k = 0; k < order;) {
    const double d = f[static_cast<std::size_t>(k) * (order + 1)];
    if (ipiv[k] > 0 || k + 1 == order) {
      if (std::abs(d) <= tiny)
        ++zero;
      else if (d < 0.0)
        ++neg;
      ++k;
    } else {
      const double b = f[static_cast<std::size_t>(k) * (order + 1) + 1];
      const double c = f[static_cast<std::size_t>(k + 1) * (order + 1)];
      block_inertia(d, b, c, tiny, neg, zero);
      k += 2;
    }
  }
  *maxfrt = std::max(order, 1);
  info[14] = neg;  // INFO(15): negative eigenvalues
  if (zero > 0) {
    info[0] = 3;  // rank deficient: INFO(2) = rank
    info[1] = order - zero;
  }
}

void solve(int* n, double* a, int*, int* iw, int*, double*, int*, double* rhs, int*, int*, int*,
           double*) {
  const int order = *n;
  if (order <= 0) return;
  const int one = 1;
  int lapack_info = 0;
  dsytrs_("L", n, &one, a + iw[0], n, iw + kHeader, rhs, n, &lapack_info);
}

void initialise(int* icntl, double* cntl) {
  std::fill(icntl, icntl + 30, 0);
  std::fill(cntl, cntl + 5, 0.0);
}

}  // namespace dense_kkt_detail

void install_dense_kkt_solver() {
  static std::once_flag once;
  std::call_once(once, [] {
    LSL_setMA27(&dense_kkt_detail::analyse, &dense_kkt_detail::factorise, &dense_kkt_detail::solve,
                &dense_kkt_detail::initialise);
  });
}

}  // namespace hetuav::nlp

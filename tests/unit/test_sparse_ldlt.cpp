// The dense KKT routines behind Ipopt's MA27 interface: solutions and inertia against Eigen's
// symmetric eigensolver, rank deficiency, workspace negotiation, and Ipopt end to end on
// Hock-Schittkowski problem 71 (known optimum) with the dense and the MUMPS backends.
#include <gtest/gtest.h>

#include <thread>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <vector>

#include "hetuav/model/random.hpp"
#include "nlp/nlp.hpp"
#include "nlp/sparse_ldlt.hpp"

namespace {

namespace dk = hetuav::nlp::sparse_ldlt_detail;

constexpr double kSolveTol = 1e-9;  // relative residual of a well-conditioned system

struct Triplets {
  int n = 0;
  std::vector<int> irn, icn;  // 1-based
  std::vector<double> val;
};

// Lower or upper entries at random, some split into two duplicates (MA27 sums them).
Triplets to_triplets(const Eigen::MatrixXd& A, hetuav::Rng& rng) {
  Triplets t;
  t.n = static_cast<int>(A.rows());
  for (int j = 0; j < t.n; ++j)
    for (int i = j; i < t.n; ++i) {
      if (A(i, j) == 0.0) continue;
      const bool upper = rng.uniform() < 0.5;
      const int r = upper ? j : i, c = upper ? i : j;
      if (rng.uniform() < 0.2) {
        t.irn.push_back(r + 1);
        t.icn.push_back(c + 1);
        t.val.push_back(0.25 * A(i, j));
        t.irn.push_back(r + 1);
        t.icn.push_back(c + 1);
        t.val.push_back(0.75 * A(i, j));
      } else {
        t.irn.push_back(r + 1);
        t.icn.push_back(c + 1);
        t.val.push_back(A(i, j));
      }
    }
  return t;
}

struct Factor {
  std::vector<double> a;
  std::vector<int> iw;
  std::array<int, 20> info{};
};

Factor factorise(Triplets& t) {
  int nz = static_cast<int>(t.val.size()), nsteps = 0, iflag = 0, maxfrt = 0;
  std::array<int, 30> icntl{};
  std::array<double, 5> cntl{};
  std::array<int, 20> info{};
  double ops = 0.0;
  dk::analyse(&t.n, &nz, t.irn.data(), t.icn.data(), nullptr, nullptr, nullptr, nullptr, &nsteps,
              &iflag, icntl.data(), cntl.data(), info.data(), &ops);
  EXPECT_EQ(iflag, 0);
  Factor f;
  f.a.assign(static_cast<std::size_t>(info[4]), 0.0);
  f.iw.assign(static_cast<std::size_t>(info[5]), 0);
  std::copy(t.val.begin(), t.val.end(), f.a.begin());
  int la = static_cast<int>(f.a.size()), liw = static_cast<int>(f.iw.size());
  dk::factorise(&t.n, &nz, t.irn.data(), t.icn.data(), f.a.data(), &la, f.iw.data(), &liw, nullptr,
                &nsteps, &maxfrt, nullptr, icntl.data(), cntl.data(), f.info.data());
  return f;
}

Eigen::VectorXd solve(Factor& f, int n, const Eigen::VectorXd& b) {
  Eigen::VectorXd x = b;
  int la = static_cast<int>(f.a.size()), liw = static_cast<int>(f.iw.size()), maxfrt = n,
      nsteps = 1;
  std::vector<double> w(static_cast<std::size_t>(n));
  dk::solve(&n, f.a.data(), &la, f.iw.data(), &liw, w.data(), &maxfrt, x.data(), nullptr, &nsteps,
            nullptr, nullptr);
  return x;
}

// KKT-shaped: [H, J^T; J, -D] with H symmetric indefinite, D >= 0 diagonal (zero or not).
Eigen::MatrixXd random_kkt(hetuav::Rng& rng, int nx, int nc, bool zero_block) {
  const int n = nx + nc;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j <= i; ++j)
      if (i == j || rng.uniform() < 0.3) A(i, j) = A(j, i) = rng.normal();
  for (int r = 0; r < nc; ++r) {
    for (int j = 0; j < nx; ++j)
      if (rng.uniform() < 0.5) A(nx + r, j) = A(j, nx + r) = rng.normal();
    A(nx + r, r % nx) = A(r % nx, nx + r) = 1.0 + rng.uniform();  // full row rank
    if (!zero_block) A(nx + r, nx + r) = -rng.uniform();
  }
  return A;
}

TEST(SparseLdlt, SolvesAndCountsNegativeEigenvaluesLikeAnEigensolver) {
  hetuav::Rng rng(7);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int nx = 1 + static_cast<int>(rng.uniform() * 40);
    const int nc = static_cast<int>(rng.uniform() * std::min(nx, 25));
    const Eigen::MatrixXd A = random_kkt(rng, nx, nc, trial % 2 == 0);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
    const Eigen::VectorXd ev = es.eigenvalues();
    const double smallest = ev.cwiseAbs().minCoeff();
    if (smallest < 1e-6 * ev.cwiseAbs().maxCoeff()) continue;  // nearly singular: skip
    Triplets t = to_triplets(A, rng);
    Factor f = factorise(t);
    ASSERT_EQ(f.info[0], 0) << "trial " << trial;
    EXPECT_EQ(f.info[14], (ev.array() < 0.0).count()) << "negative eigenvalues, trial " << trial;
    const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(A.rows(), [&] { return rng.normal(); });
    const Eigen::VectorXd x = solve(f, t.n, b);
    const double cond = ev.cwiseAbs().maxCoeff() / smallest;
    EXPECT_LE((A * x - b).norm() / b.norm(), kSolveTol * std::max(1.0, cond / 1e3))
        << "trial " << trial;
    ++checked;
  }
  EXPECT_GE(checked, 150);
}

TEST(SparseLdlt, FlagsRankDeficiency) {
  hetuav::Rng rng(3);
  Eigen::MatrixXd A = random_kkt(rng, 6, 3, true);
  A.row(4).setZero();  // an empty row and column: an exact zero pivot
  A.col(4).setZero();
  Triplets t = to_triplets(A, rng);
  const Factor f = factorise(t);
  EXPECT_EQ(f.info[0], 3) << "MA27's rank-deficiency warning";
  EXPECT_EQ(f.info[1], 8) << "rank";
}

TEST(SparseLdlt, AsksForMoreWorkspaceWhenGivenTooLittle) {
  hetuav::Rng rng(5);
  Triplets t = to_triplets(random_kkt(rng, 5, 2, false), rng);
  int nz = static_cast<int>(t.val.size()), nsteps = 1, maxfrt = 0;
  std::vector<double> a(t.val);
  std::vector<int> iw(20);
  int la = static_cast<int>(a.size()), liw = static_cast<int>(iw.size());
  std::array<int, 20> info{};
  dk::factorise(&t.n, &nz, t.irn.data(), t.icn.data(), a.data(), &la, iw.data(), &liw, nullptr,
                &nsteps, &maxfrt, nullptr, nullptr, nullptr, info.data());
  EXPECT_EQ(info[0], -3) << "integer workspace";
  EXPECT_GT(info[1], liw);
  iw.assign(static_cast<std::size_t>(info[1]), 0);
  liw = info[1];
  dk::factorise(&t.n, &nz, t.irn.data(), t.icn.data(), a.data(), &la, iw.data(), &liw, nullptr,
                &nsteps, &maxfrt, nullptr, nullptr, nullptr, info.data());
  EXPECT_EQ(info[0], -4) << "real workspace";
  EXPECT_GT(info[1], la);
}

// Ipopt's augmented system for inequality rows, permuted at random:
//   [H + Sx, 0, J^T; 0, Ss, -I; J, -I, -delta I]
// with H block diagonal (2x2 blocks, indefinite) plus a few dense couplings, J sparse, the
// slack weights Ss spread over 1e-10 .. 1e2 (tiny ones force 2x2 pivots: inactive rows).
Eigen::MatrixXd ipopt_kkt(hetuav::Rng& rng, int nx, int m, double delta) {
  const int n = nx + 2 * m;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  for (int b = 0; b + 1 < nx; b += 2) {
    const double p = rng.normal(), q = rng.normal(), r = rng.normal();
    A(b, b) = p;
    A(b + 1, b + 1) = r;
    A(b, b + 1) = A(b + 1, b) = q;
  }
  for (int i = 0; i < nx; ++i) A(i, i) += std::pow(10.0, rng.uniform(-3.0, 1.0));
  for (int c = 0; c < 3; ++c) {
    const int i = static_cast<int>(rng.uniform() * nx), j = static_cast<int>(rng.uniform() * nx);
    if (i != j) A(i, j) = A(j, i) = rng.normal();
  }
  for (int r = 0; r < m; ++r) {
    const int s = nx + r, y = nx + m + r;
    A(s, s) = std::pow(10.0, rng.uniform(-10.0, 2.0));
    A(s, y) = A(y, s) = -1.0;
    A(y, y) = -delta;
    for (int j = 0; j < nx; ++j)
      if (rng.uniform() < 0.15) A(y, j) = A(j, y) = rng.normal();
    const int j = r % nx;
    A(y, j) = A(j, y) = 1.0 + rng.uniform();
  }
  Eigen::PermutationMatrix<Eigen::Dynamic> P(n);
  P.setIdentity();
  for (int i = n - 1; i > 0; --i)
    std::swap(P.indices()[i], P.indices()[static_cast<int>(rng.uniform() * (i + 1))]);
  return P * A * P.transpose();
}

Factor factorise_with(Triplets& t, dk::Method method, double pivot_threshold = 0.0) {
  Factor f = factorise(t);  // sizes the workspaces (and checks analyse)
  int nz = static_cast<int>(t.val.size());
  std::copy(t.val.begin(), t.val.end(), f.a.begin());
  int la = static_cast<int>(f.a.size()), liw = static_cast<int>(f.iw.size());
  std::array<double, 5> cntl{pivot_threshold, 0, 0, 0, 0};
  dk::factorise_with(method, &t.n, &nz, t.irn.data(), t.icn.data(), f.a.data(), &la, f.iw.data(),
                     &liw, cntl.data(), f.info.data());
  return f;
}

TEST(SparseLdlt, SparseFactorisationMatchesAnEigensolverOnIpoptShapedSystems) {
  hetuav::Rng rng(11);
  int sparse_used = 0, checked = 0, with_tail = 0, without_tail = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const int nx = 6 + trial % 40, m = 3 + (trial * 7) % 30;
    const Eigen::MatrixXd A = ipopt_kkt(rng, nx, m, trial % 3 == 0 ? 1e-8 : 0.0);
    Triplets t = to_triplets(A, rng);
    for (const double u : {0.0, 1e-4}) {
      Factor f = factorise_with(t, dk::Method::kSparse, u);
      ASSERT_EQ(f.info[0], 0) << "trial " << trial;
      sparse_used += dk::method_used(f.iw.data()) == dk::Method::kSparse;
      (dk::tail_order(f.iw.data()) > 0 ? with_tail : without_tail) += 1;
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
      const Eigen::VectorXd ev = es.eigenvalues();
      EXPECT_EQ(f.info[14], (ev.array() < 0.0).count()) << "trial " << trial << " u " << u;
      const Eigen::VectorXd b =
          Eigen::VectorXd::NullaryExpr(A.rows(), [&] { return rng.normal(); });
      const Eigen::VectorXd x = solve(f, t.n, b);
      const double cond = ev.cwiseAbs().maxCoeff() / ev.cwiseAbs().minCoeff();
      // Threshold pivoting bounds growth by 1/u per pivot, not absolutely: Ipopt refines.
      EXPECT_LE((A * x - b).norm() / b.norm(), 1e-6 * std::max(1.0, cond / 1e6))
          << "trial " << trial << " u " << u << " cond " << cond;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 240);
  EXPECT_GE(sparse_used, 230) << "the sparse factorisation gave up too often";
  EXPECT_GE(with_tail, 40) << "the dense tail is exercised";
  EXPECT_GE(without_tail, 40) << "so are factorisations without one";
}

// Ipopt refactorises one pattern many times in the same arrays. With MA27's ikeep (marked by
// analyse()), a factorisation after a sparse one clears only the entries that one wrote; every
// refactorisation (new values on the pattern, some with Hessian shifts that change the pivots)
// must give what a factorisation in fresh, zero-filled arrays gives.
TEST(SparseLdlt, RefactorisingInPlaceMatchesFreshArrays) {
  hetuav::Rng rng(29);
  int refactorised = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const int nx = 8 + trial % 30, m = 4 + (trial * 5) % 25;
    const Eigen::MatrixXd A0 = ipopt_kkt(rng, nx, m, 0.0);
    Triplets t = to_triplets(A0, rng);
    int nz = static_cast<int>(t.val.size()), nsteps = 0, iflag = 0;
    std::array<int, 30> icntl{};
    std::array<double, 5> cntl{};
    std::array<int, 20> info{};
    double ops = 0.0;
    std::vector<int> ikeep(static_cast<std::size_t>(3 * t.n), -7);
    dk::analyse(&t.n, &nz, t.irn.data(), t.icn.data(), nullptr, nullptr, ikeep.data(), nullptr,
                &nsteps, &iflag, icntl.data(), cntl.data(), info.data(), &ops);
    Factor kept;
    kept.a.assign(static_cast<std::size_t>(info[4]), 1e300);  // garbage: never read as zeros
    kept.iw.assign(static_cast<std::size_t>(info[5]), 0);
    int la = static_cast<int>(kept.a.size()), liw = static_cast<int>(kept.iw.size());
    for (int round = 0; round < 6; ++round) {
      // New values on the same pattern; every other round a Hessian shift as Ipopt adds.
      Triplets r = t;
      for (auto& v : r.val) v *= 0.5 + rng.uniform();
      if (round % 2 == 1)
        for (std::size_t e = 0; e < r.val.size(); ++e)
          if (r.irn[e] == r.icn[e] && r.irn[e] <= nx) r.val[e] += std::pow(10.0, round);
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(t.n, t.n);
      for (std::size_t e = 0; e < r.val.size(); ++e) {
        const int i = r.irn[e] - 1, j = r.icn[e] - 1;
        A(i, j) += r.val[e];
        if (i != j) A(j, i) += r.val[e];
      }
      std::copy(r.val.begin(), r.val.end(), kept.a.begin());
      dk::factorise_with(dk::Method::kSparse, &t.n, &nz, r.irn.data(), r.icn.data(), kept.a.data(),
                         &la, kept.iw.data(), &liw, cntl.data(), kept.info.data(), ikeep.data());
      const Factor fresh = factorise_with(r, dk::Method::kSparse);
      ASSERT_EQ(kept.info[0], fresh.info[0]) << "trial " << trial << " round " << round;
      EXPECT_EQ(kept.info[14], fresh.info[14]) << "trial " << trial << " round " << round;
      const Eigen::VectorXd b =
          Eigen::VectorXd::NullaryExpr(A.rows(), [&] { return rng.normal(); });
      Factor copy = fresh;
      const Eigen::VectorXd x = solve(kept, t.n, b), y = solve(copy, t.n, b);
      EXPECT_LE((x - y).norm(), 1e-12 * std::max(1.0, y.norm()))
          << "trial " << trial << " round " << round;
      refactorised += round > 0 && dk::method_used(kept.iw.data()) == dk::Method::kSparse;
    }
  }
  EXPECT_GE(refactorised, 140);
}

// Ipopt's inertia correction adds delta_x up to 1e20 to the Hessian block of [H + delta_x I,
// J^T; J, 0]; with J of full row rank the inertia is then exactly (n, m, 0), however small the
// Schur complement -J J^T / delta_x gets. A constraint node with a zero diagonal is pivoted
// with its largest neighbour as a 2x2 block [[0, b], [b, delta_x]], whose negative eigenvalue
// -b^2 / delta_x vanishes beside delta_x / 2 in floating point: counted from the eigenvalues
// it came out 0 (and was dropped), so the factorisation reported too few negative eigenvalues
// and Ipopt, seeing "wrong inertia" at every delta_x, went to its restoration phase (direct-NLP
// starts ended in "Restoration Failed"). The count now comes from the block's determinant.
TEST(SparseLdlt, InertiaIsExactWhateverTheHessianShift) {
  // The smallest case: the constraint node first, so it is the first pivot candidate.
  for (const double shift : {1e2, 1e8, 1e16}) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3);
    A(0, 1) = A(1, 0) = 0.1;  // constraint 0 on variable 1
    A(1, 1) = shift;
    A(2, 2) = 1.0;
    hetuav::Rng rng(3);
    Triplets t = to_triplets(A, rng);
    Factor f = factorise_with(t, dk::Method::kSparse);
    ASSERT_EQ(f.info[0], 0) << "shift " << shift;
    EXPECT_EQ(f.info[14], 1) << "shift " << shift;
  }
  hetuav::Rng rng(29);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 8 + trial % 23, m = 2 + trial % 7;
    const double shift = std::pow(10.0, 2.0 + (trial % 5) * 4.0);  // 1e2 .. 1e18
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n + m, n + m);
    for (int i = 0; i < n; ++i) A(i, i) = shift + rng.normal();
    for (int c = 0; c < n; ++c) {
      const int i = static_cast<int>(rng.uniform() * n), j = static_cast<int>(rng.uniform() * n);
      if (i != j) A(i, j) = A(j, i) = rng.normal();
    }
    for (int r = 0; r < m; ++r) {  // row r: its own variable r (full row rank) and a few more
      A(n + r, r) = A(r, n + r) = std::pow(10.0, rng.uniform(-2.0, 1.0));
      for (int j = m; j < n; ++j)
        if (rng.uniform() < 0.2) A(n + r, j) = A(j, n + r) = rng.normal();
    }
    Eigen::PermutationMatrix<Eigen::Dynamic> P(n + m);
    P.setIdentity();
    for (int i = n + m - 1; i > 0; --i)
      std::swap(P.indices()[i], P.indices()[static_cast<int>(rng.uniform() * (i + 1))]);
    const Eigen::MatrixXd B = P * A * P.transpose();
    Triplets t = to_triplets(B, rng);
    for (const dk::Method method : {dk::Method::kSparse, dk::Method::kDense}) {
      Factor f = factorise_with(t, method);
      ASSERT_EQ(f.info[0], 0) << "trial " << trial;
      EXPECT_EQ(f.info[14], m) << "trial " << trial << " shift " << shift
                               << (method == dk::Method::kSparse ? " sparse" : " dense");
    }
  }
}

TEST(SparseLdlt, SparseFactorisationUsesTwoByTwoPivotsAndJudgesSingularTailsLikeBunchKaufman) {
  // [[0, 1], [1, 0]] (+ an isolated positive node): no 1x1 pivot is acceptable.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3);
  A(0, 1) = A(1, 0) = 1.0;
  A(2, 2) = 2.0;
  hetuav::Rng rng(1);
  Triplets t = to_triplets(A, rng);
  Factor f = factorise_with(t, dk::Method::kSparse);
  ASSERT_EQ(f.info[0], 0);
  EXPECT_EQ(dk::method_used(f.iw.data()), dk::Method::kSparse);
  EXPECT_EQ(f.info[14], 1);
  const Eigen::Vector3d b(1.0, 2.0, 3.0);
  EXPECT_LE((A * solve(f, 3, b) - b).norm(), 1e-15);
  // An empty row and column: no pivot for that node passes, it ends in the dense tail, whose
  // Bunch-Kaufman reports the rank; the solve of the rest still works (tail of one node).
  Eigen::MatrixXd B = ipopt_kkt(rng, 8, 5, 0.0);
  B.row(3).setZero();
  B.col(3).setZero();
  Triplets tb = to_triplets(B, rng);
  Factor fb = factorise_with(tb, dk::Method::kSparse);
  EXPECT_EQ(dk::method_used(fb.iw.data()), dk::Method::kSparse);
  EXPECT_GE(dk::tail_order(fb.iw.data()), 1);
  EXPECT_EQ(fb.info[0], 3);
  EXPECT_EQ(fb.info[1], static_cast<int>(B.rows()) - 1);
  Factor fd = factorise_with(tb, dk::Method::kDense);
  EXPECT_EQ(fd.info[0], 3) << "Bunch-Kaufman on the whole matrix agrees";
  EXPECT_EQ(fd.info[14], fb.info[14]) << "and so do the negative counts";
}

TEST(SparseLdlt, AutoPicksSparseForSparsePatternsAndDenseForDenseOnes) {
  hetuav::Rng rng(2);
  Triplets sparse = to_triplets(ipopt_kkt(rng, 40, 30, 0.0), rng);
  EXPECT_EQ(dk::method_used(factorise(sparse).iw.data()), dk::Method::kSparse);
  Triplets dense = to_triplets(random_kkt(rng, 30, 10, false), rng);
  EXPECT_EQ(dk::method_used(factorise(dense).iw.data()), dk::Method::kDense);
  // A dense pattern above order 400 still goes sparse (it ends in the dense tail).
  Triplets big = to_triplets(random_kkt(rng, 380, 40, false), rng);
  const Factor fb = factorise(big);
  EXPECT_EQ(dk::method_used(fb.iw.data()), dk::Method::kSparse);
  EXPECT_GT(dk::tail_order(fb.iw.data()), 0);
  EXPECT_EQ(fb.info[14], factorise_with(big, dk::Method::kDense).info[14]) << "same inertia";
}

// Hock-Schittkowski 71: min x1 x4 (x1 + x2 + x3) + x3, x1 x2 x3 x4 >= 25, sum x^2 = 40,
// 1 <= x <= 5. Optimum f* = 17.0140173 at (1, 4.7429994, 3.8211503, 1.3794082).
class Hs071 final : public hetuav::nlp::SmoothNlp {
 public:
  int n() const override { return 4; }
  int m() const override { return 2; }
  void bounds(double* xl, double* xu, double* gl, double* gu) const override {
    for (int i = 0; i < 4; ++i) xl[i] = 1.0, xu[i] = 5.0;
    gl[0] = 25.0, gu[0] = hetuav::nlp::kInf;
    gl[1] = gu[1] = 40.0;
  }
  void start(double* x) const override { x[0] = 1, x[1] = 5, x[2] = 5, x[3] = 1; }
  double f(const double* x) override { return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]; }
  void grad_f(const double* x, double* g) override {
    g[0] = x[3] * (2 * x[0] + x[1] + x[2]);
    g[1] = x[0] * x[3];
    g[2] = x[0] * x[3] + 1;
    g[3] = x[0] * (x[0] + x[1] + x[2]);
  }
  void g(const double* x, double* g) override {
    g[0] = x[0] * x[1] * x[2] * x[3];
    g[1] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
  }
  void jac_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r = {0, 0, 0, 0, 1, 1, 1, 1};
    c = {0, 1, 2, 3, 0, 1, 2, 3};
  }
  void jac_values(const double* x, double* v) override {
    v[0] = x[1] * x[2] * x[3], v[1] = x[0] * x[2] * x[3], v[2] = x[0] * x[1] * x[3];
    v[3] = x[0] * x[1] * x[2];
    for (int i = 0; i < 4; ++i) v[4 + i] = 2 * x[i];
  }
  void hess_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r.clear(), c.clear();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j <= i; ++j) r.push_back(i), c.push_back(j);
  }
  void hess_values(const double* x, double s, const double* l, double* v) override {
    // Objective.
    double H[4][4] = {{2 * x[3], x[3], x[3], 2 * x[0] + x[1] + x[2]},
                      {x[3], 0, 0, x[0]},
                      {x[3], 0, 0, x[0]},
                      {2 * x[0] + x[1] + x[2], x[0], x[0], 0}};
    for (auto& row : H)
      for (double& e : row) e *= s;
    // Product constraint.
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        if (i != j) {
          double p = 1.0;
          for (int k = 0; k < 4; ++k)
            if (k != i && k != j) p *= x[k];
          H[i][j] += l[0] * p;
        }
    for (int i = 0; i < 4; ++i) H[i][i] += 2 * l[1];
    int e = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j <= i; ++j) v[e++] = H[i][j];
  }
};

TEST(SparseLdlt, IpoptReachesTheKnownOptimumWithEitherLinearSolver) {
  const std::array<double, 4> x_star{1.0, 4.7429994, 3.8211503, 1.3794082};
  for (const auto ls : {hetuav::nlp::LinearSolver::kDense, hetuav::nlp::LinearSolver::kMumps}) {
    Hs071 p;
    hetuav::nlp::SolverOptions o;
    o.linear_solver = ls;
    o.warm_start = false;
    const auto r = hetuav::nlp::solve(p, o);
    ASSERT_EQ(r.status, hetuav::nlp::SolveStatus::kOptimal) << r.message;
    EXPECT_NEAR(r.objective, 17.0140173, 1e-6);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.x[static_cast<std::size_t>(i)], x_star[i], 1e-6);
  }
}

TEST(SparseLdlt, ConcurrentSolvesOnBothLinearSolversMatchSerialOnes) {
  // Solves on our KKT routines run concurrently (each thread on its own Ipopt application);
  // MUMPS solves are serialised. Eight threads mixing both must reproduce the serial answers
  // (the references come from this thread's application after earlier tests' solves: options
  // one solve set must not leak into the next).
  using hetuav::nlp::LinearSolver;
  auto run = [](LinearSolver ls) {
    Hs071 p;
    hetuav::nlp::SolverOptions o;
    o.linear_solver = ls;
    o.warm_start = false;
    return hetuav::nlp::solve(p, o);
  };
  const auto dense = run(LinearSolver::kDense);
  const auto mumps = run(LinearSolver::kMumps);
  ASSERT_EQ(dense.status, hetuav::nlp::SolveStatus::kOptimal);
  ASSERT_EQ(mumps.status, hetuav::nlp::SolveStatus::kOptimal);
  constexpr int kThreads = 8, kSolves = 25;
  std::vector<int> mismatches(kThreads, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < kSolves; ++i) {
        const bool use_mumps = (t + i) % 3 == 0;
        const auto r = run(use_mumps ? LinearSolver::kMumps : LinearSolver::kDense);
        const auto& ref = use_mumps ? mumps : dense;
        if (r.status != ref.status || r.x != ref.x || r.iterations != ref.iterations)
          ++mismatches[static_cast<std::size_t>(t)];
      }
    });
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(mismatches[static_cast<std::size_t>(t)], 0) << t;
}

}  // namespace

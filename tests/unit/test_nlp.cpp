// The quad-log NLP's exact derivatives against central finite differences.
#include <gtest/gtest.h>

#include <unistd.h>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

#include "hetuav/model/random.hpp"
#include "hetuav/testing/random_problem.hpp"
#include "nlp/quad_log_nlp.hpp"
#include "precoding/precoding_common.hpp"

namespace {

using hetuav::nlp::CMat;
using hetuav::nlp::QuadLogNlp;
using hetuav::nlp::QuadLogRow;

constexpr double kStep = 1e-6;
constexpr double kGradTol = 1e-6;  // relative to max(1, |value|)

CMat random_hermitian(hetuav::Rng& rng, int M) {
  CMat A(M, M);
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < M; ++j) A(i, j) = {rng.normal(), rng.normal()};
  return A + A.adjoint();
}

QuadLogNlp make(hetuav::Rng& rng, hetuav::nlp::BlockForm form = hetuav::nlp::BlockForm::kFactor) {
  const bool hermitian = form == hetuav::nlp::BlockForm::kHermitian;
  const int M = hermitian ? 2 : 3, C = hermitian ? 2 : 2, B = 2, S = 3;
  QuadLogNlp q(M, C, B, S, form);
  QuadLogRow f;
  f.quad.emplace_back(0, random_hermitian(rng, M));
  f.linear.emplace_back(0, 0.7);
  f.logs.emplace_back(1, -1.3);
  q.set_objective(f);
  for (int r = 0; r < 3; ++r) {
    QuadLogRow row;
    row.constant = rng.normal();
    row.quad.emplace_back(r % B, random_hermitian(rng, M));
    if (r == 1) row.quad.emplace_back(0, random_hermitian(rng, M));  // duplicate block: merged
    row.linear.emplace_back(r % S, rng.normal());
    row.logs.emplace_back(1, rng.normal());
    row.logs.emplace_back(2, rng.normal());
    row.linear.emplace_back(2, rng.normal());  // same scalar in linear and log parts
    q.add_row(row);
  }
  q.finalize();
  return q;
}

// Gradient, rows, Jacobian and the Lagrangian's Hessian at x against central differences (and
// the rows against row_value, Eigen's products).
void expect_exact_derivatives(QuadLogNlp& q, const std::vector<double>& x,
                              const std::vector<double>& lambda) {
  const int n = q.n(), m = q.m();
  ASSERT_EQ(static_cast<int>(lambda.size()), m);
  std::vector<double> grad(static_cast<std::size_t>(n));
  q.grad_f(x.data(), grad.data());
  for (int i = 0; i < n; ++i) {
    auto xp = x, xm = x;
    xp[i] += kStep;
    xm[i] -= kStep;
    const double fd = (q.f(xp.data()) - q.f(xm.data())) / (2 * kStep);
    EXPECT_NEAR(grad[i], fd, kGradTol * std::max(1.0, std::abs(fd))) << "df/dx" << i;
  }
  std::vector<double> gx(static_cast<std::size_t>(m));
  q.g(x.data(), gx.data());
  for (std::size_t r = 0; r < q.rows().size(); ++r) {
    const double ref = q.row_value(q.rows()[r], x.data());
    EXPECT_NEAR(gx[r], ref, 1e-12 * std::max(1.0, std::abs(ref)));
  }
  std::vector<int> jr, jc;
  q.jac_structure(jr, jc);
  std::vector<double> jv(jr.size());
  q.jac_values(x.data(), jv.data());
  std::vector<std::vector<double>> J(static_cast<std::size_t>(m),
                                     std::vector<double>(static_cast<std::size_t>(n), 0.0));
  for (std::size_t e = 0; e < jr.size(); ++e) J[jr[e]][jc[e]] += jv[e];
  for (int i = 0; i < n; ++i) {
    auto xp = x, xm = x;
    xp[i] += kStep;
    xm[i] -= kStep;
    std::vector<double> gp(static_cast<std::size_t>(m)), gm(static_cast<std::size_t>(m));
    q.g(xp.data(), gp.data());
    q.g(xm.data(), gm.data());
    for (int r = 0; r < m; ++r) {
      const double fd = (gp[r] - gm[r]) / (2 * kStep);
      EXPECT_NEAR(J[r][i], fd, kGradTol * std::max(1.0, std::abs(fd))) << "dg" << r << "/dx" << i;
    }
  }
  const double sigma = 0.8;
  auto lag_grad = [&](const std::vector<double>& xx) {
    std::vector<double> g(static_cast<std::size_t>(n));
    q.grad_f(xx.data(), g.data());
    for (auto& v : g) v *= sigma;
    std::vector<double> vals(jr.size());
    q.jac_values(xx.data(), vals.data());
    for (std::size_t e = 0; e < jr.size(); ++e) g[jc[e]] += lambda[jr[e]] * vals[e];
    return g;
  };
  std::vector<int> hr, hc;
  q.hess_structure(hr, hc);
  std::vector<double> hv(hr.size());
  q.hess_values(x.data(), sigma, lambda.data(), hv.data());
  std::vector<std::vector<double>> H(static_cast<std::size_t>(n),
                                     std::vector<double>(static_cast<std::size_t>(n), 0.0));
  for (std::size_t e = 0; e < hr.size(); ++e) {
    ASSERT_GE(hr[e], hc[e]) << "Hessian entries must be in the lower triangle";
    H[hr[e]][hc[e]] += hv[e];
    if (hr[e] != hc[e]) H[hc[e]][hr[e]] += hv[e];
  }
  for (int i = 0; i < n; ++i) {
    auto xp = x, xm = x;
    xp[i] += kStep;
    xm[i] -= kStep;
    const auto gp = lag_grad(xp), gm = lag_grad(xm);
    for (int j = 0; j < n; ++j) {
      const double fd = (gp[j] - gm[j]) / (2 * kStep);
      EXPECT_NEAR(H[j][i], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "H" << j << "," << i;
    }
  }
}

TEST(QuadLogNlp, DerivativesMatchFiniteDifferences) {
  hetuav::Rng rng(42);
  QuadLogNlp q = make(rng);
  std::vector<double> x(static_cast<std::size_t>(q.n()));
  for (auto& v : x) v = rng.normal();
  for (int s = 0; s < 3; ++s) x[static_cast<std::size_t>(q.scalar_index(s))] = 0.5 + rng.uniform();
  expect_exact_derivatives(q, x, {0.3, -1.1, 0.6});
}

// The Hermitian form: 4 reals per block (W_00, W_11, Re W_10, Im W_10), every row linear in
// them, one cone row 2 det W / tr W per block after the rows; derivatives exact at points with
// positive diagonals (also outside the PSD cone, where Ipopt's iterates may be).
TEST(QuadLogNlp, HermitianFormDerivativesMatchFiniteDifferences) {
  hetuav::Rng rng(43);
  QuadLogNlp q = make(rng, hetuav::nlp::BlockForm::kHermitian);
  ASSERT_EQ(q.n(), 2 * 4 + 3);
  ASSERT_EQ(q.m(), 3 + 2);
  for (int trial = 0; trial < 4; ++trial) {
    std::vector<double> x(static_cast<std::size_t>(q.n()));
    for (auto& v : x) v = rng.normal();
    for (int b = 0; b < 2; ++b)
      for (int d = 0; d < 2; ++d) x[static_cast<std::size_t>(4 * b + d)] = 0.3 + rng.uniform();
    for (int s = 0; s < 3; ++s)
      x[static_cast<std::size_t>(q.scalar_index(s))] = 0.5 + rng.uniform();
    expect_exact_derivatives(q, x, {0.3, -1.1, 0.6, -0.7, 0.4});
  }
}

// The cone row: 2 det W / tr W (>= 0 exactly on PSD W), concave wherever tr W > 0 (its Hessian
// negative semidefinite: a convex constraint for Ipopt), and block_value a factor of W's PSD
// part (V V^H = W for PSD W).
TEST(QuadLogNlp, HermitianConeRowIsConcaveAndExactOnThePsdCone) {
  hetuav::Rng rng(44);
  QuadLogNlp q(2, 2, 1, 0, hetuav::nlp::BlockForm::kHermitian);
  QuadLogRow f;
  f.quad.emplace_back(0, CMat::Identity(2, 2));
  q.set_objective(f);
  q.finalize();
  ASSERT_EQ(q.m(), 1);
  std::vector<double> lo(4), hi(4), glo(1), ghi(1);
  q.bounds(lo.data(), hi.data(), glo.data(), ghi.data());
  EXPECT_EQ(lo[0], 0.0);
  EXPECT_EQ(lo[1], 0.0);
  EXPECT_EQ(glo[0], 0.0);
  std::vector<int> hr, hc;
  q.hess_structure(hr, hc);
  int psd = 0;
  for (int trial = 0; trial < 200; ++trial) {
    CMat W(2, 2);
    const double a = 2.0 * rng.uniform() + 1e-3, d = 2.0 * rng.uniform() + 1e-3;
    const std::complex<double> off(rng.normal(), rng.normal());
    W << a, std::conj(off), off, d;
    const std::vector<double> x{a, d, off.real(), off.imag()};
    double g = 0.0;
    q.g(x.data(), &g);
    const double det = a * d - std::norm(off);
    EXPECT_NEAR(g, 2.0 * det / (a + d), 1e-12 * std::max(1.0, std::abs(g)));
    const double lmin = Eigen::SelfAdjointEigenSolver<CMat>(W).eigenvalues()[0];
    EXPECT_EQ(g >= 0.0, lmin >= 0.0) << "lambda_min " << lmin << ", row " << g;
    if (lmin >= 0.0) {
      ++psd;
      const CMat V = q.block_value(x.data(), 0);
      EXPECT_LT((V * V.adjoint() - W).norm(), 1e-12 * W.norm());
    }
    const double lambda = 1.0;
    std::vector<double> hv(hr.size());
    q.hess_values(x.data(), 0.0, &lambda, hv.data());
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    for (std::size_t e = 0; e < hr.size(); ++e) {
      H(hr[e], hc[e]) += hv[e];
      if (hr[e] != hc[e]) H(hc[e], hr[e]) += hv[e];
    }
    const double top = Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(H).eigenvalues()[3];
    EXPECT_LE(top, 1e-9 * H.norm()) << "the cone row's Hessian must be negative semidefinite";
  }
  EXPECT_GT(psd, 20);
  EXPECT_LT(psd, 180);
  EXPECT_THROW(QuadLogNlp(3, 3, 1, 0, hetuav::nlp::BlockForm::kHermitian), std::invalid_argument);
}

// The sign-safe Hessian of a convex problem (set_convex_hessian): with multipliers of any sign
// the Lagrangian's Hessian is positive semidefinite (where the exact one is not), and with the
// signs a convex problem's multipliers have at its solution (lambda_r c <= 0 for every log term
// c log2 y of row r, lambda <= 0 for the concave cone rows) it is the exact Hessian.
TEST(QuadLogNlp, ConvexHessianIsPsdAndExactForRightSignedMultipliers) {
  hetuav::Rng rng(45);
  const int B = 2, S = 4;
  auto build = [&](bool convex) {
    QuadLogNlp q(2, 2, B, S, hetuav::nlp::BlockForm::kHermitian);
    QuadLogRow f;  // minimise: linear parts and a convex -log term
    f.quad.emplace_back(0, CMat::Identity(2, 2));
    f.linear.emplace_back(0, -1.0);
    f.logs.emplace_back(3, -0.8);
    q.set_objective(f);
    for (int r = 0; r < 4; ++r) {
      QuadLogRow row;
      row.quad.emplace_back(r % B, CMat::Identity(2, 2) * (0.5 + r));
      row.linear.emplace_back(r % S, 1.0);
      // One sign of log coefficient per row: rows 0 and 2 concave (+log), rows 1 and 3 convex.
      const double sign = r % 2 == 0 ? 1.0 : -1.0;
      row.logs.emplace_back(1, sign * (0.5 + r));
      row.logs.emplace_back(2, sign * 0.7);
      q.add_row(row);
    }
    q.finalize();
    q.set_convex_hessian(convex);
    return q;
  };
  QuadLogNlp exact = build(false), safe = build(true);
  const int n = exact.n(), m = exact.m();
  ASSERT_EQ(m, 4 + B);
  std::vector<int> hr, hc;
  exact.hess_structure(hr, hc);
  auto dense = [&](QuadLogNlp& q, const std::vector<double>& x, const std::vector<double>& l) {
    std::vector<double> hv(hr.size());
    q.hess_values(x.data(), 0.9, l.data(), hv.data());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t e = 0; e < hr.size(); ++e) {
      H(hr[e], hc[e]) += hv[e];
      if (hr[e] != hc[e]) H(hc[e], hr[e]) += hv[e];
    }
    return H;
  };
  auto lowest = [](const Eigen::MatrixXd& H) {
    return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(H).eigenvalues()[0];
  };
  int exact_indefinite = 0;
  for (int trial = 0; trial < 100; ++trial) {
    std::vector<double> x(static_cast<std::size_t>(n));
    for (auto& v : x) v = rng.normal();
    for (int b = 0; b < B; ++b)
      for (int d = 0; d < 2; ++d) x[static_cast<std::size_t>(4 * b + d)] = 0.2 + rng.uniform();
    for (int s = 0; s < S; ++s)
      x[static_cast<std::size_t>(exact.scalar_index(s))] = 0.3 + rng.uniform();
    std::vector<double> mixed(static_cast<std::size_t>(m)), right(static_cast<std::size_t>(m));
    for (int r = 0; r < m; ++r) {
      mixed[static_cast<std::size_t>(r)] = 2.0 * rng.normal();
      const double size = std::abs(mixed[static_cast<std::size_t>(r)]);
      // Concave rows (+log, the cone rows) take lambda <= 0, convex rows (-log) lambda >= 0.
      right[static_cast<std::size_t>(r)] = r < 4 && r % 2 == 1 ? size : -size;
    }
    const Eigen::MatrixXd Hm = dense(safe, x, mixed);
    EXPECT_GE(lowest(Hm), -1e-10 * std::max(1.0, Hm.norm())) << "trial " << trial;
    if (lowest(dense(exact, x, mixed)) < -1e-6) ++exact_indefinite;
    const Eigen::MatrixXd He = dense(exact, x, right), Hs = dense(safe, x, right);
    EXPECT_LE((He - Hs).norm(), 1e-12 * std::max(1.0, He.norm())) << "trial " << trial;
    EXPECT_GE(lowest(He), -1e-10 * std::max(1.0, He.norm())) << "trial " << trial;
  }
  EXPECT_GT(exact_indefinite, 50) << "mixed signs should make the exact Hessian indefinite";
}

// min tr(G W) over PSD W with tr W = 1 is lambda_min(G) (closed form), at W = u u^H.
constexpr double kEigTol = 1e-6;

struct EigProblem {
  QuadLogNlp q;
  CMat G;
};

EigProblem min_eigen_problem(hetuav::Rng& rng, int M, hetuav::nlp::BlockForm form) {
  EigProblem p{QuadLogNlp(M, M, 1, 0, form), random_hermitian(rng, M)};
  QuadLogRow f;
  f.quad.emplace_back(0, p.G);
  p.q.set_objective(f);
  QuadLogRow trace;
  trace.quad.emplace_back(0, CMat::Identity(M, M));
  trace.lo = trace.hi = 1.0;
  p.q.add_row(trace);
  p.q.finalize();
  CMat V(M, M);
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < M; ++j) V(i, j) = {rng.normal(), rng.normal()};
  p.q.set_start(
      {form == hetuav::nlp::BlockForm::kCholesky ? hetuav::detail::cholesky_factor(V) : V}, {});
  return p;
}

TEST(QuadLogNlp, EveryBlockFormReachesTheMinimumEigenvalue) {
  using hetuav::nlp::BlockForm;
  hetuav::Rng rng(7);
  for (int M = 1; M <= 4; ++M)
    for (BlockForm form : {BlockForm::kFactor, BlockForm::kCholesky, BlockForm::kHermitian}) {
      if (form == BlockForm::kHermitian && M != 2) continue;  // the cone form is M = 2 only
      EigProblem p = min_eigen_problem(rng, M, form);
      hetuav::nlp::SolverOptions so;
      so.warm_start = false;
      const auto r = hetuav::nlp::solve(p.q, so);
      ASSERT_FALSE(r.x.empty()) << "M " << M << ": " << r.message;
      const double lmin = Eigen::SelfAdjointEigenSolver<CMat>(p.G).eigenvalues()[0];
      EXPECT_NEAR(r.objective, lmin, kEigTol * std::max(1.0, std::abs(lmin))) << "M " << M;
      if (form == BlockForm::kCholesky) {
        const CMat L = p.q.block_value(r.x.data(), 0);
        for (int i = 0; i < M; ++i) {
          EXPECT_EQ(L(i, i).imag(), 0.0);
          EXPECT_GE(L(i, i).real(), 0.0);
          for (int j = i + 1; j < M; ++j) EXPECT_EQ(L(i, j), std::complex<double>(0.0)) << i << j;
        }
      }
    }
}

// The rank-one Cholesky form (columns = 1: w_0 real, of either sign, no phase gauge) reaches
// the same minimum: min w^H G w over |w| = 1 is lambda_min(G), from any start.
TEST(QuadLogNlp, RankOneCholeskyFormReachesTheMinimumEigenvalue) {
  hetuav::Rng rng(13);
  for (int M = 1; M <= 4; ++M)
    for (int trial = 0; trial < 3; ++trial) {
      QuadLogNlp q(M, 1, 1, 0, hetuav::nlp::BlockForm::kCholesky);
      const CMat G = random_hermitian(rng, M);
      QuadLogRow f;
      f.quad.emplace_back(0, G);
      q.set_objective(f);
      QuadLogRow norm;
      norm.quad.emplace_back(0, CMat::Identity(M, M));
      norm.lo = norm.hi = 1.0;
      q.add_row(norm);
      q.finalize();
      CMat w(M, 1);
      for (int i = 0; i < M; ++i) w(i, 0) = {rng.normal(), rng.normal()};
      w(0, 0) = (trial == 0 ? -1.0 : 1.0) * std::abs(w(0, 0));  // a negative w_0 is allowed
      q.set_start({w}, {});
      hetuav::nlp::SolverOptions so;
      so.warm_start = false;
      const auto r = hetuav::nlp::solve(q, so);
      ASSERT_FALSE(r.x.empty()) << "M " << M << ": " << r.message;
      const double lmin = Eigen::SelfAdjointEigenSolver<CMat>(G).eigenvalues()[0];
      EXPECT_NEAR(r.objective, lmin, kEigTol * std::max(1.0, std::abs(lmin))) << "M " << M;
      EXPECT_EQ(q.block_value(r.x.data(), 0)(0, 0).imag(), 0.0) << "M " << M;
    }
}

// HETUAV_IPOPT_LOG_DIR: an Ipopt application created while it is set (each thread has its
// own) appends its solves' logs to a file there; none is written otherwise.
TEST(Nlp, IpoptLogsGoToFilesOnlyWhenAsked) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("hetuav-ipopt-log-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto solve_on_new_thread = [] {
    std::thread t([] {
      hetuav::Rng rng(5);
      EigProblem p = min_eigen_problem(rng, 2, hetuav::nlp::BlockForm::kCholesky);
      hetuav::nlp::SolverOptions so;
      so.warm_start = false;
      EXPECT_FALSE(hetuav::nlp::solve(p.q, so).x.empty());
    });
    t.join();
  };
  solve_on_new_thread();
  EXPECT_TRUE(std::filesystem::is_empty(dir)) << "no log without the variable";
  ::setenv("HETUAV_IPOPT_LOG_DIR", dir.c_str(), 1);
  solve_on_new_thread();
  ::unsetenv("HETUAV_IPOPT_LOG_DIR");
  std::string text;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(e.path());
    text.append(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  EXPECT_NE(text.find("EXIT: Optimal Solution Found."), std::string::npos) << text.substr(0, 200);
  std::filesystem::remove_all(dir);
}

TEST(Nlp, WarmMultipliersRestartAtTheSolution) {
  hetuav::Rng rng(11);
  EigProblem p = min_eigen_problem(rng, 3, hetuav::nlp::BlockForm::kCholesky);
  hetuav::nlp::SolverOptions so;
  so.warm_start = false;
  const auto cold = hetuav::nlp::solve(p.q, so);
  ASSERT_EQ(cold.multipliers.lambda.size(), 1u);
  ASSERT_EQ(cold.multipliers.z_lo.size(), static_cast<std::size_t>(p.q.n()));
  // Lagrangian tr(G W) + lambda (tr W - 1): stationary at lambda = -lambda_min(G).
  const double lmin = Eigen::SelfAdjointEigenSolver<CMat>(p.G).eigenvalues()[0];
  EXPECT_NEAR(cold.multipliers.lambda[0], -lmin, kEigTol * std::max(1.0, std::abs(lmin)));
  // From the solution and its multipliers with a small barrier, Ipopt is done at once (from the
  // solution alone it needs a step to find the multipliers).
  p.q.set_start_vector(cold.x);
  so.warm_start = true;
  so.warm_multipliers = cold.multipliers;
  so.mu_init = 1e-9;
  const auto warm = hetuav::nlp::solve(p.q, so);
  EXPECT_NEAR(warm.objective, cold.objective, kEigTol);
  EXPECT_EQ(warm.iterations, 0);
  // Multipliers of another size are ignored: a normal solve to the same optimum.
  so.warm_multipliers->lambda.push_back(0.0);
  so.mu_init = 0.1;
  const auto other = hetuav::nlp::solve(p.q, so);
  EXPECT_NEAR(other.objective, cold.objective, kEigTol);
}

TEST(PrecodingCommon, CholeskyFactorKeepsTheGramMatrix) {
  hetuav::Rng rng(3);
  for (int M = 1; M <= 4; ++M)
    for (int C : {1, M}) {
      for (int rank_one = 0; rank_one < 2; ++rank_one) {
        CMat V(M, C);
        for (int i = 0; i < M; ++i)
          for (int j = 0; j < C; ++j) V(i, j) = {rng.normal(), rng.normal()};
        if (rank_one && C > 1)
          for (int j = 1; j < C; ++j) V.col(j) = (0.5 * j) * V.col(0);
        const CMat L = hetuav::detail::cholesky_factor(V);
        ASSERT_EQ(L.rows(), M);
        ASSERT_EQ(L.cols(), M);
        const CMat W = V * V.adjoint();
        EXPECT_LE((L * L.adjoint() - W).norm(), 1e-12 * W.norm()) << "M " << M << " C " << C;
        for (int i = 0; i < M; ++i) {
          EXPECT_EQ(L(i, i).imag(), 0.0);
          EXPECT_GE(L(i, i).real(), 0.0);
          for (int j = i + 1; j < M; ++j) EXPECT_EQ(L(i, j), std::complex<double>(0.0));
        }
      }
    }
  EXPECT_EQ(hetuav::detail::cholesky_factor(CMat::Zero(2, 2)).norm(), 0.0);
}

// NlpBuilder's total covariances: a row holds T_k instead of most of UAV k's streams (minus
// those it lacks), and M^2 equality rows tie T_k to the streams; every row then takes the value
// of the affine it stands for wherever T_k = sum_s W_ks (at the start; in the cone form, whose
// rows are linear in W, at any Hermitian point too), with fewer Jacobian entries. Every block
// form: the cone form (M = 2), M x M Cholesky factors, rank-one vectors in a basis (the direct
// NLP's form).
TEST(PrecodingCommon, TotalCovarianceBlocksKeepEveryRowsValue) {
  using hetuav::detail::Affine;
  using hetuav::detail::NlpBuilder;
  using hetuav::nlp::BlockForm;
  hetuav::Rng rng(17);
  int checked[2] = {0, 0};               // M = 2, M = 4
  std::size_t nnz[3][2] = {};            // Jacobian entries per form, without and with the totals
  int built_with_totals[3] = {0, 0, 0};  // UAVs given a total, per form
  for (int t = 0; t < 300 && checked[0] + checked[1] < 6; ++t) {
    const hetuav::PrecodingProblem p = hetuav::random_precoding_problem(7000 + t);
    if (p.uavs() < 2 || p.served_count() < 3 || checked[p.antennas == 4] >= 3) continue;
    ++checked[p.antennas == 4];
    const hetuav::PrecodingProblem np = hetuav::detail::normalise(p);
    const int K = np.uavs(), M = np.antennas;
    std::vector<std::vector<bool>> variable(static_cast<std::size_t>(K));
    hetuav::detail::Iterate full(static_cast<std::size_t>(K)), vec(static_cast<std::size_t>(K));
    for (int k = 0; k < K; ++k) {
      const std::size_t n = np.served[static_cast<std::size_t>(k)].size();
      variable[static_cast<std::size_t>(k)].assign(n + 1, n > 0);
      for (std::size_t s = 0; s < n + 1; ++s) {
        CMat V = CMat::Zero(M, M);
        if (n > 0)
          for (int a = 0; a < M * M; ++a) V(a % M, a / M) = {rng.normal(), rng.normal()};
        full[static_cast<std::size_t>(k)].push_back(V);
        vec[static_cast<std::size_t>(k)].push_back(V.col(0));
      }
    }
    const hetuav::detail::RsmaTerms T{np};
    std::vector<Affine> affines;
    for (int k = 0; k < K; ++k) {
      const auto& served = np.served[static_cast<std::size_t>(k)];
      for (std::size_t j = 0; j < served.size(); ++j) {
        affines.push_back(T.gt_N(k, served[j]));
        affines.push_back(T.gt_B(k, served[j]));
        affines.push_back(T.gt_D(k, served[j], static_cast<int>(j)));
        for (int e : np.eves_of(k)) affines.push_back(T.eve_Y(k, e, static_cast<int>(j)));
      }
      if (served.empty()) continue;
      for (int e : np.eves_of(k)) {
        affines.push_back(T.eve_Z(k, e));
        affines.push_back(T.eve_U(k, e));
      }
    }
    // The cone form's second point: every stream a random Hermitian matrix (its rows are
    // linear in W, PSD or not), each total the sum of its UAV's streams.
    std::vector<std::vector<CMat>> W(static_cast<std::size_t>(K));
    for (int k = 0; k < K; ++k)
      for (std::size_t s = 0; s < full[static_cast<std::size_t>(k)].size(); ++s)
        W[static_cast<std::size_t>(k)].push_back(random_hermitian(rng, M));
    auto put = [](std::vector<double>& x, int offset, const CMat& H) {
      x[static_cast<std::size_t>(offset)] = H(0, 0).real();
      x[static_cast<std::size_t>(offset) + 1] = H(1, 1).real();
      x[static_cast<std::size_t>(offset) + 2] = H(1, 0).real();
      x[static_cast<std::size_t>(offset) + 3] = H(1, 0).imag();
    };
    enum class Form { kCone, kCholesky, kVectors };
    for (const Form form : {Form::kCone, Form::kCholesky, Form::kVectors}) {
      if (form == Form::kCone && M != 2) continue;
      const hetuav::detail::Iterate& start = form == Form::kVectors ? vec : full;
      for (const bool totals : {false, true}) {
        const std::string what = "instance " + std::to_string(t) + " form " +
                                 std::to_string(static_cast<int>(form)) + " totals " +
                                 std::to_string(totals);
        NlpBuilder nb(np, variable, form == Form::kVectors ? 1 : M,
                      form == Form::kCone ? BlockForm::kHermitian : BlockForm::kCholesky,
                      form == Form::kVectors ? &vec : nullptr, totals);
        for (const Affine& X : affines) {
          QuadLogRow r;
          r.constant = X.c0;
          nb.add_affine(r, X, 1.0);
          nb.row(std::move(r));
        }
        int with_total = 0;
        for (int k = 0; k < K; ++k) with_total += nb.total_scalar(k) >= 0;
        if (!totals || M != 2) {  // (M = 4: none, see NlpBuilder)
          EXPECT_EQ(with_total, 0) << what;
        }
        built_with_totals[static_cast<int>(form)] += with_total;
        auto q = nb.build(QuadLogRow{}, start);
        std::vector<double> x(static_cast<std::size_t>(q->n())),
            g(static_cast<std::size_t>(q->m()));
        q->start(x.data());
        q->g(x.data(), g.data());
        for (std::size_t r = 0; r < affines.size(); ++r) {
          const double ref = affines[r].value(start);
          EXPECT_NEAR(g[r], ref, 1e-10 * std::max(1.0, std::abs(ref))) << what << " row " << r;
        }
        for (std::size_t r = affines.size(); r < q->rows().size(); ++r) {
          if (q->rows()[r].lo == q->rows()[r].hi) {
            EXPECT_NEAR(g[r], 0.0, 1e-10) << what << ": T_k = sum_s W_ks at the start";
          }
        }
        if (form == Form::kCone) {
          for (int k = 0; k < K; ++k) {
            CMat sum = CMat::Zero(2, 2);
            for (std::size_t s = 0; s < W[static_cast<std::size_t>(k)].size(); ++s) {
              const int b = nb.block(k, static_cast<int>(s));
              if (b < 0) continue;
              put(x, q->block_offset(b), W[static_cast<std::size_t>(k)][s]);
              sum += W[static_cast<std::size_t>(k)][s];
            }
            if (nb.total_scalar(k) >= 0) put(x, q->scalar_index(nb.total_scalar(k)), sum);
          }
          q->g(x.data(), g.data());
          for (std::size_t r = 0; r < affines.size(); ++r) {
            double ref = affines[r].c0;
            for (const auto& term : affines[r].terms)
              ref += term.coef *
                     (term.h->adjoint() *
                      W[static_cast<std::size_t>(term.k)][static_cast<std::size_t>(term.s)] *
                      *term.h)(0, 0)
                         .real();
            EXPECT_NEAR(g[r], ref, 1e-10 * std::max(1.0, std::abs(ref))) << what << " row " << r;
          }
        }
        std::vector<int> jr, jc;
        q->jac_structure(jr, jc);
        nnz[static_cast<int>(form)][totals] += jr.size();
      }
    }
  }
  EXPECT_EQ(checked[0], 3);
  EXPECT_EQ(checked[1], 3);
  for (int f = 0; f < 3; ++f) {
    EXPECT_GT(built_with_totals[f], 0) << "form " << f;
    EXPECT_LT(nnz[f][1], nnz[f][0]) << "form " << f;
  }
}

}  // namespace

// A small nonconvex NLP (quartic double wells, a ball and a bilinear row), started outside
// the feasible set: Ipopt's path moves in and out of it.
class WellsNlp final : public hetuav::nlp::SmoothNlp {
 public:
  explicit WellsNlp(hetuav::Rng& rng) {
    for (int i = 0; i < 3; ++i) {
      a_[i] = 0.5 + rng.uniform();
      b_[i] = 1.0 + 3.0 * rng.uniform();
      c_[i] = rng.normal();
    }
    lo_ = 0.5 * rng.normal();
  }
  int n() const override { return 3; }
  int m() const override { return 2; }
  void bounds(double* xl, double* xu, double* gl, double* gu) const override {
    for (int i = 0; i < 3; ++i) {
      xl[i] = -hetuav::nlp::kInf;
      xu[i] = hetuav::nlp::kInf;
    }
    gl[0] = -hetuav::nlp::kInf;
    gu[0] = 4.0;  // |x|^2 <= 4
    gl[1] = lo_;  // x0 x1 + x2 >= lo
    gu[1] = hetuav::nlp::kInf;
  }
  void start(double* x0) const override {
    x0[0] = 3.0;
    x0[1] = -2.5;
    x0[2] = 2.0;
  }
  double f(const double* x) override {
    double v = x[0] * x[1];
    for (int i = 0; i < 3; ++i) v += a_[i] * std::pow(x[i], 4) - b_[i] * x[i] * x[i] + c_[i] * x[i];
    return v;
  }
  void grad_f(const double* x, double* g) override {
    for (int i = 0; i < 3; ++i) g[i] = 4 * a_[i] * std::pow(x[i], 3) - 2 * b_[i] * x[i] + c_[i];
    g[0] += x[1];
    g[1] += x[0];
  }
  void g(const double* x, double* g) override {
    g[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
    g[1] = x[0] * x[1] + x[2];
  }
  void jac_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r = {0, 0, 0, 1, 1, 1};
    c = {0, 1, 2, 0, 1, 2};
  }
  void jac_values(const double* x, double* v) override {
    v[0] = 2 * x[0];
    v[1] = 2 * x[1];
    v[2] = 2 * x[2];
    v[3] = x[1];
    v[4] = x[0];
    v[5] = 1.0;
  }
  void hess_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r = {0, 1, 1, 2};
    c = {0, 0, 1, 2};
  }
  void hess_values(const double* x, double sigma, const double* l, double* v) override {
    v[0] = sigma * (12 * a_[0] * x[0] * x[0] - 2 * b_[0]) + 2 * l[0];
    v[1] = sigma + l[1];
    v[2] = sigma * (12 * a_[1] * x[1] * x[1] - 2 * b_[1]) + 2 * l[0];
    v[3] = sigma * (12 * a_[2] * x[2] * x[2] - 2 * b_[2]) + 2 * l[0];
  }
  double violation(const double* x) {
    double gx[2];
    g(x, gx);
    return std::max({0.0, gx[0] - 4.0, lo_ - gx[1]});
  }

 private:
  double a_[3], b_[3], c_[3], lo_ = 0.0;
};

// best_iterate_violation: Ipopt's path is deterministic, so the final point of a solve stopped
// at max_iter = k is its k-th iterate; the best iterate of a solve stopped at K must be the
// lowest feasible one among those (the start is infeasible), found by replaying the path.
TEST(Nlp, BestIterateIsTheLowestFeasibleIterateOfThePath) {
  constexpr double kViolation = 1e-7;
  constexpr int kMaxIter = 40;
  int best_beats_last = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    hetuav::Rng rng(seed);
    WellsNlp p(rng);
    hetuav::nlp::SolverOptions so;
    so.warm_start = false;
    so.best_iterate_violation = kViolation;
    double lowest = std::numeric_limits<double>::infinity();
    std::vector<double> lowest_x;
    for (int k = 1; k <= kMaxIter; ++k) {
      so.max_iter = k;
      const auto r = hetuav::nlp::solve(p, so);
      ASSERT_EQ(r.x.size(), 3u) << "seed " << seed << " k " << k << ": " << r.message;
      if (r.iterations < k) break;  // converged: the path ends here
      // The k-th iterate joins the replayed candidates.
      if (p.violation(r.x.data()) <= kViolation && p.f(r.x.data()) < lowest) {
        lowest = p.f(r.x.data());
        lowest_x = r.x;
      }
      if (lowest_x.empty()) {
        EXPECT_TRUE(r.best_x.empty()) << "seed " << seed << " k " << k;
        continue;
      }
      ASSERT_EQ(r.best_x.size(), 3u) << "seed " << seed << " k " << k;
      EXPECT_LE(p.violation(r.best_x.data()), kViolation);
      EXPECT_NEAR(r.best_objective, p.f(r.best_x.data()), 1e-12 * std::max(1.0, std::abs(lowest)));
      EXPECT_NEAR(r.best_objective, lowest, 1e-12 * std::max(1.0, std::abs(lowest)))
          << "seed " << seed << " k " << k;
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.best_x[i], lowest_x[i], 1e-12);
      if (p.violation(r.x.data()) > kViolation || p.f(r.x.data()) > lowest + 1e-9)
        ++best_beats_last;
    }
    hetuav::nlp::SolverOptions off;  // the default: no tracking
    off.warm_start = false;
    EXPECT_TRUE(hetuav::nlp::solve(p, off).best_x.empty()) << "tracking is off by default";
  }
  EXPECT_GT(best_beats_last, 0) << "no path where an earlier iterate beats the last one";
  for (double bad :
       {-1e-7, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    hetuav::nlp::SolverOptions so;
    so.best_iterate_violation = bad;
    EXPECT_THROW(so.validate(), std::invalid_argument) << bad;
  }
  std::printf("iteration limits where an earlier feasible iterate beat the last: %d\n",
              best_beats_last);
}

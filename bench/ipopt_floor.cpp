// hetuav-bench-ipopt: what one Ipopt solve costs through our adapter before any model work, on
// this machine. A separable problem of n variables with one coupling constraint,
//
//   minimise sum_i (x_i - t_i)^2   subject to  sum_i x_i^2 <= 1,  -1 <= x_i <= 1,
//
// (t_i = 1 / sqrt(i + 1): the constraint is active) has a diagonal Hessian and a single dense
// Jacobian row, so its KKT factorisation and evaluations are negligible: the time is Ipopt's own
// per-solve set-up (options, algorithm objects) and per-iteration bookkeeping. Solving it with
// max_iter = 1 and to convergence separates the two. S2DC pays these for every convex step
// (tens of solves, hundreds to thousands of Ipopt iterations per slot).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "nlp/nlp.hpp"

namespace {

using Clock = std::chrono::steady_clock;

class SeparableNlp final : public hetuav::nlp::SmoothNlp {
 public:
  explicit SeparableNlp(int n) : n_(n) {}
  int n() const override { return n_; }
  int m() const override { return 1; }
  void bounds(double* xl, double* xu, double* gl, double* gu) const override {
    for (int i = 0; i < n_; ++i) xl[i] = -1.0, xu[i] = 1.0;
    gl[0] = -hetuav::nlp::kInf, gu[0] = 1.0;
  }
  void start(double* x0) const override {
    for (int i = 0; i < n_; ++i) x0[i] = 0.0;
  }
  double f(const double* x) override {
    double v = 0.0;
    for (int i = 0; i < n_; ++i) v += (x[i] - target(i)) * (x[i] - target(i));
    return v;
  }
  void grad_f(const double* x, double* g) override {
    for (int i = 0; i < n_; ++i) g[i] = 2.0 * (x[i] - target(i));
  }
  void g(const double* x, double* g) override {
    g[0] = 0.0;
    for (int i = 0; i < n_; ++i) g[0] += x[i] * x[i];
  }
  void jac_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r.assign(static_cast<std::size_t>(n_), 0);
    c.resize(static_cast<std::size_t>(n_));
    for (int i = 0; i < n_; ++i) c[static_cast<std::size_t>(i)] = i;
  }
  void jac_values(const double* x, double* v) override {
    for (int i = 0; i < n_; ++i) v[i] = 2.0 * x[i];
  }
  void hess_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r.resize(static_cast<std::size_t>(n_));
    c.resize(static_cast<std::size_t>(n_));
    for (int i = 0; i < n_; ++i)
      r[static_cast<std::size_t>(i)] = c[static_cast<std::size_t>(i)] = i;
  }
  void hess_values(const double*, double sigma, const double* lambda, double* v) override {
    for (int i = 0; i < n_; ++i) v[i] = 2.0 * sigma + 2.0 * lambda[0];
  }

 private:
  static double target(int i) { return 1.0 / std::sqrt(i + 1.0); }
  int n_;
};

struct Timing {
  double ms_per_solve = 0.0;
  double iterations_per_solve = 0.0;
};

Timing time_solves(int n, int solves, int max_iter) {
  hetuav::nlp::SolverOptions o;
  o.max_iter = max_iter;
  o.warm_start = false;
  o.linear_solver = hetuav::nlp::LinearSolver::kDense;
  long long iterations = 0;
  const auto t0 = Clock::now();
  for (int s = 0; s < solves; ++s) {
    SeparableNlp p(n);
    iterations += hetuav::nlp::solve(p, o).iterations;
  }
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return {ms / solves, static_cast<double>(iterations) / solves};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hetuav-bench-ipopt: Ipopt's own cost per solve and per iteration"};
  int solves = 300;
  app.add_option("--solves", solves, "Solves per row")->check(CLI::Range(10, 100000));
  CLI11_PARSE(app, argc, argv);
  std::printf(
      "| n | Ipopt iterations per solve | ms per solve | ms per solve at max_iter 1 | "
      "ms per further iteration |\n|---|---|---|---|---|\n");
  for (int n : {4, 32, 128}) {
    time_solves(n, 10, 100);  // first solves on this thread build its Ipopt application
    const Timing one = time_solves(n, solves, 1);
    const Timing full = time_solves(n, solves, 100);
    const double per_iteration =
        (full.ms_per_solve - one.ms_per_solve) /
        std::max(1e-9, full.iterations_per_solve - one.iterations_per_solve);
    std::printf("| %d | %.1f | %.3f | %.3f | %.3f |\n", n, full.iterations_per_solve,
                full.ms_per_solve, one.ms_per_solve, per_iteration);
  }
  return 0;
}

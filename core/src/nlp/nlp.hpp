// A smooth nonlinear program with exact first and second derivatives, described without any
// solver types. The Ipopt adapter (ipopt_solver.cpp) is the only code that sees Ipopt.
//
//   minimise f(x)  subject to  x_lo <= x <= x_hi,  g_lo <= g(x) <= g_hi
//
// Sparse structures are (row, col) lists fixed at set-up; the Hessian of the Lagrangian
// sigma * f + sum_j lambda_j g_j is given by its lower triangle.
#pragma once

#include <chrono>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace hetuav::nlp {

inline constexpr double kInf = 1e20;  // Ipopt's default "no bound" magnitude

class SmoothNlp {
 public:
  virtual ~SmoothNlp() = default;
  virtual int n() const = 0;
  virtual int m() const = 0;
  virtual void bounds(double* x_lo, double* x_hi, double* g_lo, double* g_hi) const = 0;
  virtual void start(double* x0) const = 0;
  virtual double f(const double* x) = 0;
  virtual void grad_f(const double* x, double* grad) = 0;
  virtual void g(const double* x, double* g) = 0;
  /// Jacobian structure (called once) and values in the same order.
  virtual void jac_structure(std::vector<int>& rows, std::vector<int>& cols) const = 0;
  virtual void jac_values(const double* x, double* values) = 0;
  /// Lower-triangular Hessian-of-the-Lagrangian structure (row >= col) and values.
  virtual void hess_structure(std::vector<int>& rows, std::vector<int>& cols) const = 0;
  virtual void hess_values(const double* x, double sigma, const double* lambda, double* values) = 0;
};

enum class SolveStatus {
  kOptimal,         ///< converged to tolerance
  kAcceptable,      ///< converged to the acceptable tolerance
  kIterationLimit,  ///< iteration budget used up
  kTimeLimit,       ///< the time budget (deadline) ran out
  kInfeasible,      ///< locally infeasible / restoration failed
  kNumericalError,  ///< evaluation error, too-small step, or another solver failure
};
const char* to_string(SolveStatus s);

/// Ipopt's linear solver for the KKT systems.
enum class LinearSolver {
  kAuto,  ///< ours (sparse_ldlt.hpp) when the KKT order (at most n + 2 m) is <=
          ///< kSparseLdltMaxOrder, else MUMPS
  kDense,  ///< our sparse / Bunch-Kaufman LDL^T through Ipopt's MA27 interface (sparse_ldlt.hpp)
  kMumps,  ///< Debian's MUMPS (sparse multifrontal)
};

/// Ipopt's multipliers: of the lower and upper variable bounds (n each) and of the rows (m).
struct Multipliers {
  std::vector<double> z_lo, z_hi, lambda;
};

struct SolverOptions {
  double tol = 1e-8;                     ///< Ipopt `tol`
  double acceptable_tol = 1e-6;          ///< Ipopt `acceptable_tol`
  double constr_viol_tol = 1e-9;         ///< Ipopt `constr_viol_tol` (absolute)
  int max_iter = 300;                    ///< Ipopt `max_iter`
  std::string mu_strategy = "monotone";  ///< Ipopt `mu_strategy`
  double mu_init = 0.1;                  ///< Ipopt `mu_init` (small for starts near the optimum)
  std::optional<std::chrono::steady_clock::time_point> deadline;  ///< wall-clock budget
  bool warm_start = true;  ///< start from SmoothNlp::start with small bound pushes
  /// Also start from these multipliers (Ipopt's warm_start_init_point; used only when their
  /// sizes match the NLP): a sequence of similar NLPs (S2DC's DC steps) then starts each solve
  /// near its primal-dual solution, with mu_init at the level of the previous solve's barrier.
  std::optional<Multipliers> warm_multipliers;
  LinearSolver linear_solver = LinearSolver::kAuto;
  /// Keep the best feasible iterate (0: off). Ipopt answers with its last iterate; on a
  /// nonconvex NLP stopped by the iteration limit or the deadline that one can be infeasible or
  /// worse than an earlier iterate (the direct NLP reaches its optimum, then wanders off through
  /// infeasible points and ends below where it was). When > 0, every iterate of the regular
  /// phase whose constraint violation (unscaled, max norm over the rows) is at most this value
  /// is a candidate, and SolveResult::best_x holds the one with the lowest objective.
  double best_iterate_violation = 0.0;
  void validate() const;
};

struct SolveResult {
  SolveStatus status = SolveStatus::kNumericalError;
  std::vector<double> x;  ///< final primal point (filled for every status that has one)
  double objective = 0.0;
  Multipliers multipliers;  ///< at the final point (filled with x)
  /// With SolverOptions::best_iterate_violation > 0: the regular-phase iterate of lowest
  /// objective among those within that violation (the final point included), and its
  /// objective; empty when none was (or tracking is off).
  std::vector<double> best_x;
  double best_objective = 0.0;
  int iterations = 0;
  std::string message;
};

/// Fault injection for white-box tests (tests see core/src; nothing else calls it): from now
/// on every `period`-th solve returns `status` without a primal point, as a crashed or failed
/// Ipopt would. period 0 switches it off. Process-wide.
void inject_solver_faults(int period, SolveStatus status);

/// Solves the NLP with Ipopt (exact Hessian, silent; linear solver per SolverOptions). Thread-safe:
/// solves on our KKT routines (kDense, or kAuto up to kSparseLdltMaxOrder) run concurrently, each
/// thread on its own Ipopt application; solves that use MUMPS (not re-entrant in Ipopt 3.11) are
/// serialised by a process-wide mutex.
SolveResult solve(SmoothNlp& nlp, const SolverOptions& options);

}  // namespace hetuav::nlp

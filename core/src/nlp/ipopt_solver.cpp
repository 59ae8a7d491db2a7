// The Ipopt adapter: maps a SmoothNlp onto Ipopt's TNLP. The only file that includes Ipopt.
#include <IpIpoptApplication.hpp>
#include <IpIpoptCalculatedQuantities.hpp>
#include <IpIpoptData.hpp>
#include <IpOrigIpoptNLP.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <IpTNLPAdapter.hpp>
#include <IpUtils.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>

#include "hetuav/runtime/process_tuning.hpp"
#include "nlp.hpp"
#include "sparse_ldlt.hpp"

namespace hetuav::nlp {
namespace {

// True while this thread is inside an Ipopt solve (inside_ipopt_solve()).
thread_local bool t_inside_ipopt = false;

struct InsideIpopt {
  InsideIpopt() { t_inside_ipopt = true; }
  ~InsideIpopt() { t_inside_ipopt = false; }
  InsideIpopt(const InsideIpopt&) = delete;
  InsideIpopt& operator=(const InsideIpopt&) = delete;
};

using Ipopt::Index;
using Ipopt::Number;

std::atomic<int> g_fault_period{0};
std::atomic<int> g_fault_counter{0};
std::atomic<SolveStatus> g_fault_status{SolveStatus::kNumericalError};

std::mutex& ipopt_mutex() {
  static std::mutex m;
  return m;
}
std::once_flag g_ipopt_setup;

class Adapter final : public Ipopt::TNLP {
 public:
  Adapter(SmoothNlp& nlp, const SolverOptions& o) : nlp_(nlp), options_(o) {
    nlp_.jac_structure(jr_, jc_);
    nlp_.hess_structure(hr_, hc_);
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = nlp_.n();
    m = nlp_.m();
    nnz_jac = static_cast<Index>(jr_.size());
    nnz_h = static_cast<Index>(hr_.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* xl, Number* xu, Index, Number* gl, Number* gu) override {
    nlp_.bounds(xl, xu, gl, gu);
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_lo, Number* z_hi,
                          Index m, bool init_lambda, Number* lambda) override {
    const auto& w = options_.warm_multipliers;
    if (init_z || init_lambda) {
      if (!w || !warm_sizes_match(n, m)) return false;
      if (init_z) {
        std::copy(w->z_lo.begin(), w->z_lo.end(), z_lo);
        std::copy(w->z_hi.begin(), w->z_hi.end(), z_hi);
      }
      if (init_lambda) std::copy(w->lambda.begin(), w->lambda.end(), lambda);
    }
    if (init_x) nlp_.start(x);
    return true;
  }
  bool warm_sizes_match(Index n, Index m) const {
    const auto& w = options_.warm_multipliers;
    return w && w->z_lo.size() == static_cast<std::size_t>(n) &&
           w->z_hi.size() == static_cast<std::size_t>(n) &&
           w->lambda.size() == static_cast<std::size_t>(m);
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    f = nlp_.f(x);
    return std::isfinite(f);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    nlp_.grad_f(x, g);
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    nlp_.g(x, g);
    for (int j = 0; j < nlp_.m(); ++j)
      if (!std::isfinite(g[j])) return false;
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* r, Index* c,
                  Number* v) override {
    if (!v) {
      std::copy(jr_.begin(), jr_.end(), r);
      std::copy(jc_.begin(), jc_.end(), c);
    } else {
      nlp_.jac_values(x, v);
    }
    return true;
  }
  bool eval_h(Index, const Number* x, bool, Number sigma, Index, const Number* lambda, bool, Index,
              Index* r, Index* c, Number* v) override {
    if (!v) {
      std::copy(hr_.begin(), hr_.end(), r);
      std::copy(hc_.begin(), hc_.end(), c);
    } else {
      nlp_.hess_values(x, sigma, lambda, v);
    }
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Index, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData* ip_data,
                             Ipopt::IpoptCalculatedQuantities* ip_cq) override {
    if (options_.best_iterate_violation > 0.0 && mode == Ipopt::RegularMode && ip_data && ip_cq)
      track_best(*ip_data, *ip_cq);
    if (options_.deadline && std::chrono::steady_clock::now() >= *options_.deadline) {
      timed_out_ = true;
      return false;
    }
    return true;
  }
  // SolverOptions::best_iterate_violation: the current iterate becomes the best one when it is
  // feasible enough and lower. Its values are the ones Ipopt has just computed for this
  // iteration (cached); x is mapped back to the NLP's own order (fixed variables included).
  void track_best(const Ipopt::IpoptData& data, Ipopt::IpoptCalculatedQuantities& cq) {
    const Number violation = cq.unscaled_curr_nlp_constraint_violation(Ipopt::NORM_MAX);
    if (!(violation <= options_.best_iterate_violation)) return;
    const Number f = cq.unscaled_curr_f();
    if (!std::isfinite(f) || (!best_x_.empty() && !(f < best_f_))) return;
    auto* orig = dynamic_cast<Ipopt::OrigIpoptNLP*>(Ipopt::GetRawPtr(cq.GetIpoptNLP()));
    auto* tnlp = orig ? dynamic_cast<Ipopt::TNLPAdapter*>(Ipopt::GetRawPtr(orig->nlp())) : nullptr;
    if (!tnlp || !Ipopt::IsValid(data.curr())) return;
    best_x_.resize(static_cast<std::size_t>(nlp_.n()));
    tnlp->ResortX(*data.curr()->x(), best_x_.data());
    best_f_ = f;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_lo,
                         const Number* z_hi, Index m, const Number*, const Number* lambda,
                         Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    if (x) x_.assign(x, x + n);
    if (x && z_lo && z_hi && lambda) {
      mult_.z_lo.assign(z_lo, z_lo + n);
      mult_.z_hi.assign(z_hi, z_hi + n);
      mult_.lambda.assign(lambda, lambda + m);
    }
    obj_ = obj;
  }

  std::vector<double> x_;
  std::vector<double> best_x_;  // SolverOptions::best_iterate_violation
  double best_f_ = 0.0;
  Multipliers mult_;
  double obj_ = 0.0;
  bool timed_out_ = false;

 private:
  SmoothNlp& nlp_;
  SolverOptions options_;
  std::vector<int> jr_, jc_, hr_, hc_;
};

SolveStatus map_status(Ipopt::ApplicationReturnStatus s, bool timed_out) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return SolveStatus::kOptimal;
    case Ipopt::Solved_To_Acceptable_Level:
      return SolveStatus::kAcceptable;
    case Ipopt::Maximum_Iterations_Exceeded:
      return SolveStatus::kIterationLimit;
    case Ipopt::Maximum_CpuTime_Exceeded:
      return SolveStatus::kTimeLimit;
    case Ipopt::User_Requested_Stop:
      return timed_out ? SolveStatus::kTimeLimit : SolveStatus::kNumericalError;
    case Ipopt::Infeasible_Problem_Detected:
    case Ipopt::Restoration_Failed:
      return SolveStatus::kInfeasible;
    default:
      return SolveStatus::kNumericalError;
  }
}

}  // namespace

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::kOptimal:
      return "optimal";
    case SolveStatus::kAcceptable:
      return "acceptable";
    case SolveStatus::kIterationLimit:
      return "iteration_limit";
    case SolveStatus::kTimeLimit:
      return "time_limit";
    case SolveStatus::kInfeasible:
      return "infeasible";
    case SolveStatus::kNumericalError:
      return "numerical_error";
  }
  return "numerical_error";
}

void SolverOptions::validate() const {
  if (!(tol > 0.0) || !(acceptable_tol >= tol)) throw std::invalid_argument("nlp: bad tolerances");
  if (max_iter < 1) throw std::invalid_argument("nlp: max_iter must be >= 1");
  if (!(best_iterate_violation >= 0.0 && std::isfinite(best_iterate_violation)))
    throw std::invalid_argument("nlp: best_iterate_violation must be finite and >= 0");
}

void inject_solver_faults(int period, SolveStatus status) {
  g_fault_status = status;
  g_fault_counter = 0;
  g_fault_period = period < 0 ? 0 : period;
}

// Debugging aid, off unless HETUAV_IPOPT_LOG_DIR names a directory: every Ipopt application
// (one per thread, plus the MUMPS one) appends its solves' logs to ipopt-<n>.log there, at
// HETUAV_IPOPT_LOG_LEVEL (Ipopt's print levels 0-12, default 5; 8 shows each factorisation's
// inertia). Nothing is printed to the terminal either way.
static void open_debug_log(Ipopt::IpoptApplication& app) {
  const char* dir = std::getenv("HETUAV_IPOPT_LOG_DIR");
  if (!dir || !*dir) return;
  static std::atomic<int> count{0};
  const char* level_text = std::getenv("HETUAV_IPOPT_LOG_LEVEL");
  int level = level_text ? std::atoi(level_text) : 5;
  level = std::clamp(level, 0, static_cast<int>(Ipopt::J_LAST_LEVEL) - 1);
  const std::string path = std::string(dir) + "/ipopt-" + std::to_string(count++) + ".log";
  app.OpenOutputFile(path, static_cast<Ipopt::EJournalLevel>(level));
}

SolveResult solve(SmoothNlp& nlp, const SolverOptions& options) {
  options.validate();
  SolveResult result;
  if (const int period = g_fault_period.load(); period > 0 && ++g_fault_counter % period == 0) {
    result.status = g_fault_status;
    result.message = "injected solver fault";
    return result;
  }
  if (options.deadline && std::chrono::steady_clock::now() >= *options.deadline) {
    result.status = SolveStatus::kTimeLimit;
    result.message = "deadline passed before the solve";
    return result;
  }
  const long long kkt_order_bound = static_cast<long long>(nlp.n()) + 2LL * nlp.m();
  const bool dense =
      options.linear_solver == LinearSolver::kDense ||
      (options.linear_solver == LinearSolver::kAuto && kkt_order_bound <= kSparseLdltMaxOrder);
  std::call_once(g_ipopt_setup, [] {
    install_sparse_ldlt_solver();
    // Ipopt's wall clock remembers its first call in a plain static: make that call here, once.
    Ipopt::WallclockTime();
  });
  // Concurrency (Ipopt 3.11.9 read for it): MUMPS keeps process-wide state, so every solve
  // that may touch it runs on one process-wide application under a mutex (the application keeps
  // its algorithm, and with it a MUMPS instance, until its next solve, so MUMPS objects are only
  // ever built or destroyed under that mutex). Our KKT routines (sparse_ldlt.cpp) keep all their
  // state in Ipopt's arrays, Ipopt's object tags are thread-local and its other statics are a
  // wall-clock origin (set above) and a "copyright printed" flag (only ever set to true), so
  // solves on that path run concurrently, each thread on its own application.
  std::unique_lock<std::mutex> lock(ipopt_mutex(), std::defer_lock);
  if (!dense) lock.lock();
  static Ipopt::SmartPtr<Ipopt::IpoptApplication> shared_app;  // MUMPS solves, under the mutex
  thread_local Ipopt::SmartPtr<Ipopt::IpoptApplication> thread_app;
  Ipopt::SmartPtr<Ipopt::IpoptApplication>& app = dense ? thread_app : shared_app;
  // One application per thread (registering Ipopt's options is costly).
  if (Ipopt::IsNull(app)) {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> fresh = new Ipopt::IpoptApplication(false, false);
    if (fresh->Initialize("") != Ipopt::Solve_Succeeded) {
      result.message = "Ipopt failed to initialise";
      return result;
    }
    app = fresh;
    open_debug_log(*app);
  }
  // Declared after the lock, so released before it: the shared application keeps a reference
  // to this adapter until its next solve (on another thread, under the mutex), and Ipopt's
  // reference counts are not atomic.
  Ipopt::SmartPtr<Adapter> adapter = new Adapter(nlp, options);
  // Every solve starts from Ipopt's defaults: an option one solve set (a warm start's bound
  // pushes) must not carry over to the next solve on this application (the answer would then
  // depend on which thread solved what before).
  auto opts = app->Options();
  opts->clear();
  opts->SetIntegerValue("print_level", 0);
  opts->SetStringValue("sb", "yes");
  opts->SetStringValue("hessian_approximation", "exact");
  opts->SetNumericValue("tol", options.tol);
  opts->SetNumericValue("acceptable_tol", options.acceptable_tol);
  opts->SetNumericValue("constr_viol_tol", options.constr_viol_tol);
  opts->SetIntegerValue("max_iter", options.max_iter);
  opts->SetStringValue("mu_strategy", options.mu_strategy);
  if (dense) {
    opts->SetStringValue("linear_solver", "ma27");
    opts->SetStringValue("linear_system_scaling", "none");
    // analyse() asks for exactly what factorise() uses (MA27 itself needs slack for delayed
    // pivots, hence Ipopt's default factor 5).
    opts->SetNumericValue("ma27_la_init_factor", 1.0);
    opts->SetNumericValue("ma27_liw_init_factor", 1.0);
  } else {
    opts->SetStringValue("linear_solver", "mumps");
  }
  opts->SetNumericValue("mu_init", options.mu_init);
  if (options.warm_start) {
    opts->SetNumericValue("bound_push", 1e-6);
    opts->SetNumericValue("bound_frac", 1e-6);
  }
  const bool warm_duals = adapter->warm_sizes_match(nlp.n(), nlp.m());
  opts->SetStringValue("warm_start_init_point", warm_duals ? "yes" : "no");
  if (warm_duals) {
    opts->SetNumericValue("warm_start_bound_push", 1e-9);
    opts->SetNumericValue("warm_start_bound_frac", 1e-9);
    opts->SetNumericValue("warm_start_slack_bound_push", 1e-9);
    opts->SetNumericValue("warm_start_slack_bound_frac", 1e-9);
    opts->SetNumericValue("warm_start_mult_bound_push", 1e-9);
  }
  Ipopt::ApplicationReturnStatus st;
  InsideIpopt inside;
  try {
    st = app->OptimizeTNLP(adapter);
  } catch (...) {
    result.message = "Ipopt threw an exception";
    return result;
  }
  result.status = map_status(st, adapter->timed_out_);
  result.x = adapter->x_;
  result.multipliers = adapter->mult_;
  result.objective = adapter->obj_;
  result.best_x = adapter->best_x_;
  result.best_objective = adapter->best_f_;
  if (auto stats = app->Statistics(); Ipopt::IsValid(stats))
    result.iterations = stats->IterationCount();
  result.message = std::string("Ipopt status ") + std::to_string(static_cast<int>(st));
  return result;
}

}  // namespace hetuav::nlp

namespace hetuav {

bool inside_ipopt_solve() noexcept { return nlp::t_inside_ipopt; }

}  // namespace hetuav

#include "admission.hpp"

namespace hetuav::server {

SolverGate::Admit SolverGate::enter(Clock::time_point until) {
  std::unique_lock lock(mu_);
  if (active_ < workers_ && queued_ == 0) {
    ++active_;
    return Admit::kAdmitted;
  }
  if (queued_ >= queue_) return Admit::kQueueFull;
  ++queued_;
  const bool got = cv_.wait_until(lock, until, [&] { return active_ < workers_; });
  --queued_;
  if (!got) return Admit::kTimedOut;
  ++active_;
  return Admit::kAdmitted;
}

void SolverGate::leave() {
  {
    std::lock_guard lock(mu_);
    --active_;
  }
  cv_.notify_one();
}

int SolverGate::active() const {
  std::lock_guard lock(mu_);
  return active_;
}

int SolverGate::queued() const {
  std::lock_guard lock(mu_);
  return queued_;
}

double SolverGate::mean_solve_seconds() const {
  std::lock_guard lock(mu_);
  return mean_solve_s_;
}

void SolverGate::record_solve(double seconds) {
  std::lock_guard lock(mu_);
  mean_solve_s_ = mean_solve_s_ == 0.0 ? seconds : 0.8 * mean_solve_s_ + 0.2 * seconds;
}

}  // namespace hetuav::server

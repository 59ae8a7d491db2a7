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

void FifoGate::enter() {
  if (width_ == 0) return;
  std::unique_lock lock(mu_);
  if (active_ < width_ && waiting_.empty()) {
    ++active_;
    return;
  }
  Waiter me;
  waiting_.push_back(&me);
  me.cv.wait(lock, [&] { return me.go; });  // leave() handed its place over: active_ unchanged
}

void FifoGate::leave() {
  if (width_ == 0) return;
  std::lock_guard lock(mu_);
  if (waiting_.empty()) {
    --active_;
    return;
  }
  Waiter* next = waiting_.front();
  waiting_.pop_front();
  next->go = true;
  next->cv.notify_one();
}

int FifoGate::waiting() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(waiting_.size());
}

}  // namespace hetuav::server

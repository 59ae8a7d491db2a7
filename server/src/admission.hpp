// Admission control for the Ipopt-based solves: at most `workers` run at once, at most `queue`
// wait (each for a bounded time); anything beyond is refused at once so the caller can answer
// 503 + Retry-After instead of queueing without bound.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>

namespace hetuav::server {

class SolverGate {
 public:
  using Clock = std::chrono::steady_clock;
  enum class Admit { kAdmitted, kQueueFull, kTimedOut };

  SolverGate(int workers, int queue) : workers_(workers), queue_(queue) {}

  /// Takes a worker slot, waiting until `until` if none is free and the queue has room.
  Admit enter(Clock::time_point until);
  /// Returns the slot taken by a successful enter().
  void leave();

  int active() const;
  int queued() const;
  /// Mean wall time of recent solves (exponential average), seconds; 0 before the first one.
  double mean_solve_seconds() const;
  void record_solve(double seconds);

  /// Holds a slot for a scope.
  class Slot {
   public:
    explicit Slot(SolverGate& g) : g_(&g) {}
    ~Slot() { g_->leave(); }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    SolverGate* g_;
  };

 private:
  const int workers_, queue_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  int active_ = 0, queued_ = 0;
  double mean_solve_s_ = 0.0;
};

/// First come, first served admission of CPU-bound requests (/v1/plan): at most `width` run at
/// once, the others wait in arrival order. On a saturated machine this answers each request in
/// about its queue position times the service time, where letting every request run at once
/// leaves the order to the scheduler's time slices (the same mean, a far longer tail).
/// width 0: no limit.
class FifoGate {
 public:
  explicit FifoGate(int width) : width_(width) {}
  void enter();
  void leave();
  /// Requests waiting for a turn now.
  int waiting() const;

  class Slot {
   public:
    explicit Slot(FifoGate& g) : g_(&g) { g_->enter(); }
    ~Slot() { g_->leave(); }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    FifoGate* g_;
  };

 private:
  struct Waiter {
    std::condition_variable cv;
    bool go = false;
  };
  const int width_;
  mutable std::mutex mu_;
  int active_ = 0;
  std::deque<Waiter*> waiting_;
};

}  // namespace hetuav::server

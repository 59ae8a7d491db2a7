// A small fork-join pool for latency: spreads the iterations of one short loop (the UAVs of one
// swarm decision) over the calling thread and a few long-lived helper threads.
//
// run(n, f) calls f(i) once for every i in [0, n) and returns when all calls have returned.
// The caller always works too, taking indices from a shared counter, so a helper that wakes
// late (or never: it is busy with another caller's loop) only means the caller does more of
// the loop itself. One loop at a time uses the helpers; a second caller that finds them busy
// runs its loop serially rather than waiting, so under load (many concurrent requests, each
// already on its own thread) the pool adds no queueing. Nothing is allocated per run.
//
// Exceptions: in a parallel run the first exception thrown by f is rethrown in the caller after
// every started call has returned (the remaining indices may be skipped).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace hetuav {

class WorkerPool {
 public:
  /// `threads` counts the caller: threads - 1 helpers are started (1: every run is serial).
  /// Throws std::invalid_argument unless 1 <= threads <= 64.
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(helpers_.size()) + 1; }

  template <class F>
  void run(int n, F&& f) {
    using Fn = std::remove_reference_t<F>;
    run_impl(
        n, [](void* ctx, int i) { (*static_cast<Fn*>(ctx))(i); },
        const_cast<void*>(static_cast<const void*>(&f)));
  }

 private:
  using Task = void (*)(void*, int);
  void run_impl(int n, Task task, void* ctx);
  void helper_loop();
  void work(Task task, void* ctx, int n);

  std::mutex m_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> helpers_;
  std::atomic<bool> busy_{false};  ///< a parallel run holds the helpers
  // The open job (under m_); task_ == nullptr once its caller has stopped taking helpers.
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  int n_ = 0;
  std::uint64_t generation_ = 0;
  int active_ = 0;  ///< helpers inside the open job
  bool stop_ = false;
  std::atomic<int> next_{0};
  std::exception_ptr error_;
};

/// Runs f(i) for i in [0, n): over `pool` when given, else serially in the caller.
template <class F>
void run_maybe_parallel(WorkerPool* pool, int n, F&& f) {
  if (pool) {
    pool->run(n, f);
  } else {
    for (int i = 0; i < n; ++i) f(i);
  }
}

}  // namespace hetuav

#include "hetuav/runtime/worker_pool.hpp"

#include <stdexcept>
#include <utility>

namespace hetuav {

WorkerPool::WorkerPool(int threads) {
  if (threads < 1 || threads > 64)
    throw std::invalid_argument("WorkerPool: threads must be in [1, 64]");
  helpers_.reserve(static_cast<std::size_t>(threads - 1));
  for (int t = 1; t < threads; ++t) helpers_.emplace_back([this] { helper_loop(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : helpers_) t.join();
}

void WorkerPool::work(Task task, void* ctx, int n) {
  for (int i = next_.fetch_add(1, std::memory_order_relaxed); i < n;
       i = next_.fetch_add(1, std::memory_order_relaxed)) {
    try {
      task(ctx, i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(m_);
      if (!error_) error_ = std::current_exception();
      next_.store(n, std::memory_order_relaxed);  // skip what is left
    }
  }
}

void WorkerPool::helper_loop() {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(m_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    if (!task_) continue;  // woke after that job's caller stopped taking helpers
    const Task task = task_;
    void* const ctx = ctx_;
    const int n = n_;
    ++active_;
    lock.unlock();
    work(task, ctx, n);
    lock.lock();
    if (--active_ == 0) done_.notify_all();
  }
}

void WorkerPool::run_impl(int n, Task task, void* ctx) {
  if (n <= 0) return;
  if (n == 1 || helpers_.empty() || busy_.exchange(true, std::memory_order_acquire)) {
    for (int i = 0; i < n; ++i) task(ctx, i);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(m_);
    task_ = task;
    ctx_ = ctx;
    n_ = n;
    error_ = nullptr;
    next_.store(0, std::memory_order_relaxed);
    ++generation_;
  }
  wake_.notify_all();
  work(task, ctx, n);
  std::exception_ptr error;
  {
    std::unique_lock<std::mutex> lock(m_);
    task_ = nullptr;  // helpers that wake from now on do not join
    done_.wait(lock, [&] { return active_ == 0; });
    error = std::exchange(error_, nullptr);
  }
  busy_.store(false, std::memory_order_release);
  if (error) std::rethrow_exception(error);
}

}  // namespace hetuav

// Prometheus metrics of the service (text exposition format 0.0.4). Labels come from fixed
// sets (route templates, status codes, method and status names), never from request text.
#pragma once

#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace hetuav::server {

/// Cumulative-bucket histogram (Prometheus semantics).
class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds);
  void observe(double v);
  /// Appends the _bucket/_sum/_count lines of `name` with `labels` ("" or `k="v",...`).
  void render(std::string& out, const std::string& name, const std::string& labels) const;

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;  ///< per bucket (not cumulative), last = +Inf
  double sum_ = 0.0;
  std::uint64_t count_ = 0;
};

class Metrics {
 public:
  Metrics();
  void request(const std::string& route, int status, double seconds);
  void solve(const std::string& method, const std::string& status, int iterations, double seconds);
  void inference(double seconds);
  void rejection(const std::string& reason);
  void policy_reload(bool ok);
  /// The exposition text (gauges read at call time).
  std::string render() const;

  std::atomic<int> requests_in_flight{0};
  std::atomic<int> solves_in_flight{0};
  std::atomic<int> solves_queued{0};
  std::atomic<int> policies_loaded{0};
  std::atomic<bool> ready{false};

 private:
  mutable std::mutex mu_;
  std::map<std::pair<std::string, int>, std::uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  std::map<std::pair<std::string, std::string>, std::uint64_t> solves_;
  std::map<std::string, std::uint64_t> iterations_;
  std::map<std::string, Histogram> solve_seconds_;
  Histogram inference_;
  std::map<std::string, std::uint64_t> rejections_;
  std::array<std::uint64_t, 2> reloads_{};
};

}  // namespace hetuav::server

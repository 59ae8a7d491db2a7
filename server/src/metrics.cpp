#include "metrics.hpp"

#include <cmath>
#include <cstdio>

namespace hetuav::server {
namespace {

const std::vector<double> kLatencyBounds = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                            0.1,    0.25,  0.5,    1.0,   2.5,  5.0,   10.0};
const std::vector<double> kSolveBounds = {0.001, 0.005, 0.01, 0.05, 0.1,  0.25,
                                          0.5,   1.0,   2.5,  5.0,  10.0, 30.0};
const std::vector<double> kInferenceBounds = {0.0001, 0.00025, 0.0005, 0.001, 0.0025,
                                              0.005,  0.01,    0.025,  0.1};

std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

void header(std::string& out, const char* name, const char* type, const char* help) {
  out += "# HELP ";
  out += name;
  out += ' ';
  out += help;
  out += "\n# TYPE ";
  out += name;
  out += ' ';
  out += type;
  out += '\n';
}

void sample(std::string& out, const std::string& name, const std::string& labels, double v) {
  out += name;
  if (!labels.empty()) out += "{" + labels + "}";
  out += ' ';
  out += num(v);
  out += '\n';
}

std::string label(const char* k, const std::string& v) { return std::string(k) + "=\"" + v + "\""; }

}  // namespace

Histogram::Histogram(std::vector<double> bounds)
    : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::observe(double v) {
  std::size_t i = 0;
  while (i < bounds_.size() && v > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += v;
  ++count_;
}

void Histogram::render(std::string& out, const std::string& name, const std::string& labels) const {
  const std::string sep = labels.empty() ? "" : labels + ",";
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i <= bounds_.size(); ++i) {
    acc += counts_[i];
    const double le = i < bounds_.size() ? bounds_[i] : INFINITY;
    sample(out, name + "_bucket", sep + label("le", num(le)), static_cast<double>(acc));
  }
  sample(out, name + "_sum", labels, sum_);
  sample(out, name + "_count", labels, static_cast<double>(count_));
}

Metrics::Metrics() : inference_(kInferenceBounds) {}

void Metrics::request(const std::string& route, int status, double seconds) {
  std::lock_guard lock(mu_);
  ++requests_[{route, status}];
  latency_.try_emplace(route, kLatencyBounds).first->second.observe(seconds);
}

void Metrics::solve(const std::string& method, const std::string& status, int iterations,
                    double seconds) {
  std::lock_guard lock(mu_);
  ++solves_[{method, status}];
  iterations_[method] += static_cast<std::uint64_t>(iterations);
  solve_seconds_.try_emplace(method, kSolveBounds).first->second.observe(seconds);
}

void Metrics::inference(double seconds) {
  std::lock_guard lock(mu_);
  inference_.observe(seconds);
}

void Metrics::rejection(const std::string& reason) {
  std::lock_guard lock(mu_);
  ++rejections_[reason];
}

void Metrics::policy_reload(bool ok) {
  std::lock_guard lock(mu_);
  ++reloads_[ok ? 0 : 1];
}

std::string Metrics::render() const {
  std::string out;
  out.reserve(8192);
  std::lock_guard lock(mu_);
  header(out, "hetuav_http_requests_total", "counter", "HTTP requests by route and status code.");
  for (const auto& [k, v] : requests_)
    sample(out, "hetuav_http_requests_total",
           label("route", k.first) + "," + label("code", std::to_string(k.second)),
           static_cast<double>(v));
  header(out, "hetuav_http_request_duration_seconds", "histogram",
         "Time from request headers to response written, by route.");
  for (const auto& [route, h] : latency_)
    h.render(out, "hetuav_http_request_duration_seconds", label("route", route));
  header(out, "hetuav_http_requests_in_flight", "gauge", "Requests being handled.");
  sample(out, "hetuav_http_requests_in_flight", "", requests_in_flight.load());
  header(out, "hetuav_solves_in_flight", "gauge", "Ipopt-based solves running.");
  sample(out, "hetuav_solves_in_flight", "", solves_in_flight.load());
  header(out, "hetuav_solves_queued", "gauge", "Solves waiting for a solver worker.");
  sample(out, "hetuav_solves_queued", "", solves_queued.load());
  header(out, "hetuav_solves_total", "counter", "Precode solves by method and result status.");
  for (const auto& [k, v] : solves_)
    sample(out, "hetuav_solves_total", label("method", k.first) + "," + label("status", k.second),
           static_cast<double>(v));
  header(out, "hetuav_solve_iterations_total", "counter",
         "Solver iterations (S2DC: DC iterations) by method.");
  for (const auto& [m, v] : iterations_)
    sample(out, "hetuav_solve_iterations_total", label("method", m), static_cast<double>(v));
  header(out, "hetuav_solve_seconds", "histogram", "Precoder solve time by method.");
  for (const auto& [m, h] : solve_seconds_)
    h.render(out, "hetuav_solve_seconds", label("method", m));
  header(out, "hetuav_inference_seconds", "histogram", "Policy inference time per /v1/plan call.");
  inference_.render(out, "hetuav_inference_seconds", "");
  header(out, "hetuav_rejections_total", "counter", "Requests refused before handling, by reason.");
  for (const auto& [r, v] : rejections_)
    sample(out, "hetuav_rejections_total", label("reason", r), static_cast<double>(v));
  header(out, "hetuav_policies_loaded", "gauge", "Policies being served.");
  sample(out, "hetuav_policies_loaded", "", policies_loaded.load());
  header(out, "hetuav_policy_reloads_total", "counter", "Policy reloads by result.");
  sample(out, "hetuav_policy_reloads_total", label("result", "ok"),
         static_cast<double>(reloads_[0]));
  sample(out, "hetuav_policy_reloads_total", label("result", "refused"),
         static_cast<double>(reloads_[1]));
  header(out, "hetuav_ready", "gauge", "1 when the server accepts traffic (readiness).");
  sample(out, "hetuav_ready", "", ready.load() ? 1.0 : 0.0);
  return out;
}

}  // namespace hetuav::server

// The server's parts on their own: Prometheus rendering (histogram semantics, labels), the
// solver gate's admission (workers, queue, timeouts, fairness to the queue), the plan gate's
// arrival order, API keys (file format, hashes), the JSON media-type parser and the route
// table.
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <future>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "admission.hpp"
#include "auth.hpp"
#include "http.hpp"
#include "metrics.hpp"

namespace {

using hetuav::server::ApiKeys;
using hetuav::server::FifoGate;
using hetuav::server::Histogram;
using hetuav::server::Metrics;
using hetuav::server::SolverGate;
using namespace std::chrono_literals;

// The value of the sample line `name` (with its labels exactly as rendered), or NaN.
double sample(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(name + " ", 0) == 0) return std::stod(line.substr(name.size() + 1));
  return std::nan("");
}

TEST(Metrics, HistogramBucketsAreCumulativeWithInfinityLast) {
  Histogram h({0.1, 1.0});
  for (double v : {0.05, 0.1, 0.5, 2.0, 3.0}) h.observe(v);
  std::string out;
  h.render(out, "x", "k=\"v\"");
  EXPECT_EQ(sample(out, "x_bucket{k=\"v\",le=\"0.10000000000000001\"}"), 2.0);  // le is inclusive
  EXPECT_EQ(sample(out, "x_bucket{k=\"v\",le=\"1\"}"), 3.0);
  EXPECT_EQ(sample(out, "x_bucket{k=\"v\",le=\"+Inf\"}"), 5.0);
  EXPECT_DOUBLE_EQ(sample(out, "x_sum{k=\"v\"}"), 5.65);
  EXPECT_EQ(sample(out, "x_count{k=\"v\"}"), 5.0);
}

TEST(Metrics, RenderCountsByRouteCodeMethodAndReason) {
  Metrics m;
  m.request("/v1/precode", 200, 0.002);
  m.request("/v1/precode", 200, 0.004);
  m.request("/v1/precode", 503, 0.0001);
  m.solve("s2dc", "converged", 12, 0.3);
  m.rejection("solver_queue_full");
  m.policy_reload(false);
  m.solves_in_flight = 2;
  m.ready = true;
  const std::string text = m.render();
  EXPECT_EQ(sample(text, "hetuav_http_requests_total{route=\"/v1/precode\",code=\"200\"}"), 2.0);
  EXPECT_EQ(sample(text, "hetuav_http_requests_total{route=\"/v1/precode\",code=\"503\"}"), 1.0);
  EXPECT_EQ(sample(text, "hetuav_http_request_duration_seconds_count{route=\"/v1/precode\"}"), 3.0);
  EXPECT_EQ(sample(text, "hetuav_solves_total{method=\"s2dc\",status=\"converged\"}"), 1.0);
  EXPECT_EQ(sample(text, "hetuav_solve_iterations_total{method=\"s2dc\"}"), 12.0);
  EXPECT_EQ(sample(text, "hetuav_rejections_total{reason=\"solver_queue_full\"}"), 1.0);
  EXPECT_EQ(sample(text, "hetuav_policy_reloads_total{result=\"refused\"}"), 1.0);
  EXPECT_EQ(sample(text, "hetuav_policy_reloads_total{result=\"ok\"}"), 0.0);
  EXPECT_EQ(sample(text, "hetuav_solves_in_flight"), 2.0);
  EXPECT_EQ(sample(text, "hetuav_ready"), 1.0);
  // Every sample's metric has its HELP and TYPE lines (exposition format 0.0.4).
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("#", 0) == 0) continue;
    const std::string name = line.substr(0, line.find_first_of("{ "));
    ASSERT_EQ(name.rfind("hetuav_", 0), 0u) << line;
    std::string base = name;
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
      const std::string s = suffix;
      if (base.size() > s.size() && base.compare(base.size() - s.size(), s.size(), s) == 0 &&
          text.find("# TYPE " + base.substr(0, base.size() - s.size()) + " histogram") !=
              std::string::npos)
        base.resize(base.size() - s.size());
    }
    EXPECT_NE(text.find("# TYPE " + base + " "), std::string::npos) << line;
    EXPECT_NE(text.find("# HELP " + base + " "), std::string::npos) << line;
  }
}

TEST(SolverGate, AdmitsUpToTheWorkersThenQueuesThenRefuses) {
  SolverGate gate(1, 1);
  const auto soon = SolverGate::Clock::now() + 2s;
  ASSERT_EQ(gate.enter(soon), SolverGate::Admit::kAdmitted);
  EXPECT_EQ(gate.active(), 1);
  // The queue's one place: a waiter that gets the worker when it is left.
  auto waiter = std::async(std::launch::async, [&] { return gate.enter(soon); });
  while (gate.queued() == 0) std::this_thread::sleep_for(1ms);
  // Queue full: refused at once.
  const auto t0 = SolverGate::Clock::now();
  EXPECT_EQ(gate.enter(soon), SolverGate::Admit::kQueueFull);
  EXPECT_LT(SolverGate::Clock::now() - t0, 1s);
  gate.leave();
  EXPECT_EQ(waiter.get(), SolverGate::Admit::kAdmitted);
  EXPECT_EQ(gate.active(), 1);
  EXPECT_EQ(gate.queued(), 0);
  gate.leave();
  EXPECT_EQ(gate.active(), 0);
}

TEST(SolverGate, AWaiterTimesOutAndLeavesTheQueue) {
  SolverGate gate(1, 2);
  ASSERT_EQ(gate.enter(SolverGate::Clock::now() + 1s), SolverGate::Admit::kAdmitted);
  EXPECT_EQ(gate.enter(SolverGate::Clock::now() + 20ms), SolverGate::Admit::kTimedOut);
  EXPECT_EQ(gate.queued(), 0);
  {
    SolverGate::Slot slot(gate);  // the first admission's slot, left at the end of the scope
  }
  EXPECT_EQ(gate.active(), 0);
  EXPECT_EQ(gate.enter(SolverGate::Clock::now()), SolverGate::Admit::kAdmitted);
  gate.leave();
}

TEST(SolverGate, MeanSolveTimeIsAnExponentialAverage) {
  SolverGate gate(1, 0);
  EXPECT_EQ(gate.mean_solve_seconds(), 0.0);
  gate.record_solve(1.0);
  EXPECT_DOUBLE_EQ(gate.mean_solve_seconds(), 1.0);
  gate.record_solve(2.0);
  EXPECT_DOUBLE_EQ(gate.mean_solve_seconds(), 1.2);
}

TEST(FifoGate, AdmitsUpToItsWidthThenInArrivalOrder) {
  FifoGate gate(2);
  gate.enter();
  gate.enter();
  std::mutex mu;
  std::vector<int> order;
  std::vector<std::thread> waiters;
  for (int i = 0; i < 4; ++i) {
    waiters.emplace_back([&, i] {
      gate.enter();
      {
        std::lock_guard lock(mu);
        order.push_back(i);
      }
      gate.leave();
    });
    std::this_thread::sleep_for(20ms);  // queued in index order
  }
  {
    std::lock_guard lock(mu);
    EXPECT_TRUE(order.empty());  // both places taken: everyone waits
  }
  // One place freed: each waiter in turn enters, records and hands its place to the next.
  gate.leave();
  for (auto& t : waiters) t.join();
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3}));
  gate.leave();
  FifoGate open(0);  // no limit
  for (int i = 0; i < 100; ++i) open.enter();
}

TEST(ApiKeys, PlainAndHashedLinesCommentsAndBadHashes) {
  const std::string path = ::testing::TempDir() + "/hetuav-keys-" + std::to_string(::getpid());
  const ApiKeys::Hash h = ApiKeys::sha256("second-key");
  std::string hex;
  for (unsigned char c : h) {
    const char* digits = "0123456789ABCDEF";  // upper case is read too
    hex += digits[c >> 4];
    hex += digits[c & 15];
  }
  std::ofstream(path) << "# keys\n\n  first-key  \nsha256:" << hex << "\n";
  const ApiKeys keys = ApiKeys::load(path);
  EXPECT_EQ(keys.size(), 2u);
  EXPECT_TRUE(keys.accepts("first-key"));  // surrounding blanks are not part of a key
  EXPECT_TRUE(keys.accepts("second-key"));
  EXPECT_FALSE(keys.accepts("first-key "));
  EXPECT_FALSE(keys.accepts(""));
  EXPECT_FALSE(keys.accepts("sha256:" + hex));  // a hash line is not itself a key
  // The SHA-256 of "abc" (FIPS 180-2).
  const ApiKeys::Hash abc = ApiKeys::sha256("abc");
  EXPECT_EQ(abc[0], 0xba);
  EXPECT_EQ(abc[31], 0xad);
  std::ofstream(path) << "ok-key\nsha256:abc\n";
  try {
    ApiKeys::load(path);
    FAIL() << "a short hash was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("ok-key"), std::string::npos) << "a key in a message";
  }
  EXPECT_THROW(ApiKeys::load(path + ".missing"), std::runtime_error);
  std::remove(path.c_str());
  EXPECT_EQ(hetuav::server::bearer_token("Bearer abc"), "abc");
  EXPECT_EQ(hetuav::server::bearer_token("bearer   abc  "), "abc");
  EXPECT_EQ(hetuav::server::bearer_token("Bearerabc"), "");
  EXPECT_EQ(hetuav::server::bearer_token("Basic abc"), "");
  EXPECT_EQ(hetuav::server::bearer_token(""), "");
}

TEST(Http, JsonMediaTypes) {
  using hetuav::server::http::is_json_media_type;
  for (const char* ok : {"application/json", "Application/JSON", "application/json; charset=utf-8",
                         "application/json;charset=\"UTF-8\"", "application/json ; charset=utf8",
                         "application/problem+json", "application/json;"})
    EXPECT_TRUE(is_json_media_type(ok)) << ok;
  for (const char* bad : {"", "text/json", "application/xml", "application/+json",
                          "application/json; charset=latin-1", "application/json; boundary=x",
                          "application/json; charset", "application/jsonx", "multipart/form-data"})
    EXPECT_FALSE(is_json_media_type(bad)) << bad;
}

TEST(Http, RoutesAndTheScenarioTemplate) {
  using hetuav::server::http::find_route;
  ASSERT_NE(find_route("/v1/precode"), nullptr);
  EXPECT_TRUE(find_route("/v1/precode")->post);
  EXPECT_STREQ(find_route("/livez")->methods, "GET, HEAD");
  EXPECT_STREQ(find_route("/v1/scenarios/paper-4uav")->path, "/v1/scenarios/{name}");
  EXPECT_EQ(find_route("/v1/scenarios/"), nullptr);
  EXPECT_EQ(find_route("/v1/scenarios/a/b"), nullptr);
  EXPECT_EQ(find_route("/v1/precode/"), nullptr);
  EXPECT_EQ(find_route("/nope"), nullptr);
}

}  // namespace

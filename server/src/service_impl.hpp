// Service::Impl, shared by the service's three parts: lifecycle.cpp (configuration, loading,
// bind, run, drain, reload), transport.cpp (limits, pre-routing checks, errors, access log,
// the route table's wiring) and handlers.cpp (the routes). Private to server/.
#pragma once

#include <spdlog/spdlog.h>

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "admission.hpp"
#include "auth.hpp"
#include "connections.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/policy_file.hpp"
#include "hetuav/runtime/worker_pool.hpp"
#include "hetuav/server/service.hpp"
#include "http.hpp"
#include "metrics.hpp"

namespace hetuav::server {

struct Service::Impl {
  ServerConfig cfg;
  std::unique_ptr<ConnectionPool> pool;  ///< before svr: its listen loop uses the pool
  std::unique_ptr<httplib::Server> svr;  ///< an httplib::SSLServer with TLS
  Metrics metrics;
  SolverGate gate;
  FifoGate plan_gate;
  api::RequestLimits limits;
  std::shared_ptr<spdlog::logger> log;
  std::unique_ptr<WorkerPool> inference_pool;

  mutable std::mutex state_mu;
  std::shared_ptr<const api::PolicyRegistry> registry;
  std::shared_ptr<const std::map<std::string, nlohmann::json>> scenarios;
  std::shared_ptr<const ApiKeys> keys;  ///< null: no authentication

  // The admin port (cfg.admin_port >= 0): health and metrics on a pool of their own.
  std::unique_ptr<ConnectionPool> admin_pool;
  std::unique_ptr<httplib::Server> admin;
  std::thread admin_thread;
  std::atomic<int> admin_listen_fd{-1};
  int admin_port = -1;
  /// Stops the admin listener once it runs (its thread then ends).
  void stop_admin();

  std::atomic<int> listen_fd{-1};
  int port = -1;
  std::once_flag shutdown_once;
  std::mutex run_mu;
  bool run_started = false, stopped = false;
  std::atomic<bool> draining{false};

  explicit Impl(ServerConfig c);

  // ---- lifecycle.cpp
  std::shared_ptr<const api::PolicyRegistry> policies() const;
  std::shared_ptr<const std::map<std::string, nlohmann::json>> scenario_set() const;
  /// Loads policies and scenarios. At start-up a bad file is skipped (and logged); at reload
  /// any bad file refuses the whole reload. The API keys file is part of the set.
  bool load(bool startup);
  std::shared_ptr<const ApiKeys> api_keys() const;
  std::string load_error;  ///< why the last load() failed
  /// The data server (plain or TLS) and its pool; the admin server and its pool if configured.
  void make_servers();

  // ---- transport.cpp
  /// Timeouts, limits, the hooks below, then the routes (register_routes).
  void setup();
  /// The admin port's server: health and metrics only.
  void setup_admin();
  /// Whether the request may use `route` (always, without keys or on an open route).
  bool authorized(const httplib::Request& req, const http::RouteSpec& route) const;
  /// The connection pools' gauges and counters, in the exposition format.
  std::string connection_metrics() const;
  httplib::Server::HandlerResponse pre_route(const httplib::Request& req, httplib::Response& res);
  void on_error(const httplib::Request& req, httplib::Response& res);
  void on_logged(const httplib::Request& req, const httplib::Response& res);

  // ---- handlers.cpp
  using Fn = std::function<void(const httplib::Request&, httplib::Response&)>;
  void register_routes();
  /// /livez, /readyz and /metrics, on the data port and on the admin port.
  void register_health(httplib::Server& on);
  Fn guarded(Fn fn);
  int retry_after_s() const;
  void precode(const httplib::Request& req, httplib::Response& res);
  void plan(const httplib::Request& req, httplib::Response& res);
  void evaluate(const httplib::Request& req, httplib::Response& res);
  void scenario(const httplib::Request& req, httplib::Response& res);
  void scenario_list(httplib::Response& res);
  void readiness(httplib::Response& res);
};

}  // namespace hetuav::server

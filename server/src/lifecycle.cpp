// The service's lifecycle: configuration, loading policies and scenarios, bind, run, drain,
// reload, and the health probe of containers.
#include <sys/socket.h>
#include <unistd.h>

#include <spdlog/sinks/stdout_sinks.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "hetuav/api/scenario_json.hpp"
#include "service_impl.hpp"

#ifndef HETUAV_POLICIES_DIR
#define HETUAV_POLICIES_DIR ""
#endif
#ifndef HETUAV_SCENARIOS_DIR
#define HETUAV_SCENARIOS_DIR ""
#endif

namespace hetuav::server {

using http::Clock;
using nlohmann::json;

Service::Impl::Impl(ServerConfig c)
    : cfg(std::move(c)), gate(cfg.solver_workers, cfg.solver_queue) {
  if (cfg.policies_dir.empty()) cfg.policies_dir = HETUAV_POLICIES_DIR;
  if (cfg.scenarios_dir.empty()) cfg.scenarios_dir = HETUAV_SCENARIOS_DIR;
  cfg.validate();
  limits.max_deadline_ms = cfg.max_deadline_ms;
  inference_pool = std::make_unique<WorkerPool>(cfg.inference_threads);
  log = spdlog::get("hetuav");
  if (!log) log = spdlog::stderr_logger_mt("hetuav");
  log->set_level(spdlog::level::from_str(cfg.log_level));
  log->set_pattern("%Y-%m-%dT%H:%M:%S.%e%z %l %v");
  load(true);
  setup();
}

std::shared_ptr<const api::PolicyRegistry> Service::Impl::policies() const {
  std::lock_guard lock(state_mu);
  return registry;
}
std::shared_ptr<const std::map<std::string, json>> Service::Impl::scenario_set() const {
  std::lock_guard lock(state_mu);
  return scenarios;
}

bool Service::Impl::load(bool startup) {
  namespace fs = std::filesystem;
  auto reg = std::make_shared<api::PolicyRegistry>();
  std::vector<std::string> errors;
  if (!cfg.policies_dir.empty() && fs::is_directory(cfg.policies_dir)) {
    *reg = api::PolicyRegistry::load_dir(cfg.policies_dir);
    for (const auto& [file, err] : reg->errors()) errors.push_back("policy " + file + ": " + err);
  } else if (startup) {
    log->warn("policies directory '{}' not found: no policies to serve", cfg.policies_dir);
  } else {
    errors.push_back("policies directory '" + cfg.policies_dir + "' not found");
  }
  auto sc = std::make_shared<std::map<std::string, json>>();
  if (!cfg.scenarios_dir.empty() && fs::is_directory(cfg.scenarios_dir)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(cfg.scenarios_dir))
      if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      try {
        const Scenario s = api::load_scenario_file(f);
        (*sc)[s.name.empty() ? f.stem().string() : s.name] = api::scenario_to_json(s);
      } catch (const std::exception& e) {
        errors.push_back("scenario " + f.filename().string() + ": " + e.what());
      }
    }
  }
  for (const auto& e : errors) log->error("{}: {}", startup ? "skipped" : "reload refused", e);
  if (!startup && !errors.empty()) {
    metrics.policy_reload(false);
    return false;
  }
  {
    std::lock_guard lock(state_mu);
    registry = reg;
    scenarios = sc;
  }
  metrics.policies_loaded = static_cast<int>(reg->names().size());
  if (!startup) metrics.policy_reload(true);
  log->info("serving {} policies from '{}', {} scenarios from '{}'", reg->names().size(),
            cfg.policies_dir, sc->size(), cfg.scenarios_dir);
  return true;
}

Service::Service(ServerConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
Service::~Service() {
  // A socket bound but never served (shut down before run()) is closed here; once httplib's
  // listen loop ran, stop() closed it.
  if (impl_ && !impl_->run_started && impl_->listen_fd >= 0) ::close(impl_->listen_fd);
}

int Service::bind() {
  Impl& s = *impl_;
  int port = s.cfg.port;
  if (port == 0) {
    port = s.svr.bind_to_any_port(s.cfg.host);
    if (port < 0) throw std::runtime_error("cannot bind " + s.cfg.host + " on any port");
  } else if (!s.svr.bind_to_port(s.cfg.host, port)) {
    throw std::runtime_error("cannot bind " + s.cfg.host + ":" + std::to_string(port) +
                             " (in use, or not permitted)");
  }
  // httplib listens with a backlog of 5; listen() again raises it (Linux allows this).
  if (s.listen_fd >= 0) ::listen(s.listen_fd, s.cfg.listen_backlog);
  s.port = port;
  if (!s.cfg.port_file.empty()) {
    const std::string tmp = s.cfg.port_file + ".tmp";
    {
      std::ofstream f(tmp);
      f << port << "\n";
    }
    std::filesystem::rename(tmp, s.cfg.port_file);
  }
  s.log->info("listening on {}:{} ({} http threads, {} solver workers, queue {})", s.cfg.host, port,
              s.cfg.http_threads, s.cfg.solver_workers, s.cfg.solver_queue);
  return port;
}

bool Service::run() {
  {
    std::lock_guard lock(impl_->run_mu);
    if (impl_->stopped) return true;  // shut down before it started
    impl_->run_started = true;
  }
  impl_->metrics.ready = true;
  const bool ok = impl_->svr.listen_after_bind();
  impl_->metrics.ready = false;
  return ok;
}

int Service::shutdown() {
  Impl& s = *impl_;
  int left = 0;
  std::call_once(s.shutdown_once, [&s, &left] {
    s.metrics.ready = false;
    s.log->info("shutting down: readiness failed, draining (grace {} ms, timeout {} s)",
                s.cfg.drain_grace_ms, s.cfg.drain_timeout_s);
    std::this_thread::sleep_for(
        std::chrono::microseconds(static_cast<long long>(s.cfg.drain_grace_ms * 1e3)));
    // After the grace period no new request is admitted: httplib's stop() closes the listener
    // and every keep-alive connection ends after the request it is serving (a client that keeps
    // its connection open must not keep the server alive); run() then joins the workers once
    // the admitted requests are answered.
    {
      std::lock_guard lock(s.run_mu);
      s.stopped = true;
      if (!s.run_started) return;  // run() will return at once
    }
    // run() may not have entered httplib's listen loop yet; stop() only acts once it has.
    const auto give_up = Clock::now() + std::chrono::seconds(5);
    while (!s.svr.is_running() && Clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    s.svr.stop();
    const auto until = Clock::now() + std::chrono::microseconds(
                                          static_cast<long long>(s.cfg.drain_timeout_s * 1e6));
    while (s.metrics.requests_in_flight > 0 && Clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    left = s.metrics.requests_in_flight;
    if (left > 0) s.log->warn("drain timeout with {} requests in flight", left);
    s.log->info("stopped");
    s.log->flush();
  });
  return left;
}

bool Service::reload() {
  // Runs on the signal thread: nothing may escape (an unreadable directory throws).
  try {
    return impl_->load(false);
  } catch (const std::exception& e) {
    impl_->log->error("reload refused: {}", e.what());
    impl_->metrics.policy_reload(false);
    return false;
  }
}

int probe(const ServerConfig& config, const std::string& path, int timeout_ms) {
  std::string host = config.host;
  if (host == "0.0.0.0") host = "127.0.0.1";
  if (host == "::") host = "::1";
  httplib::Client cli(host, config.port);
  const auto sec = static_cast<time_t>(timeout_ms / 1000);
  const auto usec = static_cast<time_t>((timeout_ms % 1000) * 1000);
  cli.set_connection_timeout(sec, usec);
  cli.set_read_timeout(sec, usec);
  const auto res = cli.Get(path.empty() ? "/readyz" : path);
  return res && res->status == 200 ? 0 : 1;
}

}  // namespace hetuav::server

// The service's lifecycle: configuration, loading policies and scenarios, bind, run, drain,
// reload, and the health probe of containers.
#include <sys/resource.h>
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

namespace {

// What a connection the pool closes itself reads before its close: a complete response.
std::string canned_problem(int status, const char* reason, api::ErrorCode code,
                           const std::string& detail, bool retry) {
  const std::string body = http::body_text(api::problem_json(api::ApiError(code, "", detail)));
  return "HTTP/1.1 " + std::to_string(status) + " " + reason +
         "\r\nContent-Type: application/problem+json\r\nContent-Length: " +
         std::to_string(body.size()) + (retry ? "\r\nRetry-After: 1" : "") +
         "\r\nConnection: close\r\n\r\n" + body;
}

// Every connection holds a descriptor: the soft open-file limit is raised to the hard one.
void raise_open_file_limit(const ServerConfig& cfg, spdlog::logger& log) {
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) != 0) return;
  if (r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    ::setrlimit(RLIMIT_NOFILE, &r);
    ::getrlimit(RLIMIT_NOFILE, &r);
  }
  const auto need = static_cast<rlim_t>(cfg.max_connections + cfg.health_reserve + 64);
  if (r.rlim_cur != RLIM_INFINITY && r.rlim_cur < need)
    log.warn(
        "the open-file limit ({}) is below --max-connections + --health-reserve + 64 ({}): "
        "connections beyond it wait in the kernel's backlog",
        r.rlim_cur, need);
}

}  // namespace

Service::Impl::Impl(ServerConfig c)
    : cfg(std::move(c)),
      gate(cfg.solver_workers, cfg.solver_queue),
      plan_gate(cfg.plan_concurrency < 0
                    ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))
                    : cfg.plan_concurrency) {
  if (cfg.policies_dir.empty()) cfg.policies_dir = HETUAV_POLICIES_DIR;
  if (cfg.scenarios_dir.empty()) cfg.scenarios_dir = HETUAV_SCENARIOS_DIR;
  if (cfg.admin_host.empty()) cfg.admin_host = cfg.host;
  cfg.validate();
  if (!ConnectionPool::accept_hook_active())
    throw std::runtime_error(
        "the connection pool's accept() hook is not in effect: link "
        "hetuav_server statically into the program");
  limits.max_deadline_ms = cfg.max_deadline_ms;
  inference_pool = std::make_unique<WorkerPool>(cfg.inference_threads);
  log = spdlog::get("hetuav");
  if (!log) log = spdlog::stderr_logger_mt("hetuav");
  log->set_level(spdlog::level::from_str(cfg.log_level));
  log->set_pattern("%Y-%m-%dT%H:%M:%S.%e%z %l %v");
  raise_open_file_limit(cfg, *log);
  make_servers();
  if (!load(true)) throw std::invalid_argument("server config: " + load_error);
  setup();
}

void Service::Impl::make_servers() {
  ConnectionLimits data;
  data.min_threads = cfg.http_threads;
  data.max_connections = cfg.max_connections;
  data.health_reserve = cfg.health_reserve;
  data.header_timeout_s = cfg.header_timeout_s;
  data.reserve_header_timeout_s = std::min(1.0, cfg.header_timeout_s);
  data.body_timeout_s = cfg.body_timeout_s;
  data.min_body_rate = cfg.min_body_rate;
  data.tls = !cfg.tls_cert.empty();
  const std::string refusal =
      canned_problem(503, "Service Unavailable", api::ErrorCode::kTooManyConnections,
                     "the server's connection limit is reached; retry after Retry-After", true);
  if (!data.tls) {
    data.refusal = refusal;
    data.header_timeout = canned_problem(408, "Request Timeout", api::ErrorCode::kRequestTimeout,
                                         "the request's headers did not arrive within " +
                                             std::to_string(cfg.header_timeout_s) + " s",
                                         false);
    svr = std::make_unique<httplib::Server>();
  } else {
    auto tls = std::make_unique<httplib::SSLServer>(cfg.tls_cert.c_str(), cfg.tls_key.c_str());
    if (!tls->is_valid())
      throw std::invalid_argument("server config: cannot use the TLS certificate '" + cfg.tls_cert +
                                  "' with the key '" + cfg.tls_key + "'");
    svr = std::move(tls);
  }
  pool = std::make_unique<ConnectionPool>(data);
  if (cfg.admin_port < 0) return;
  ConnectionLimits probes;
  probes.min_threads = 2;
  probes.max_connections = 8;
  probes.health_reserve = 0;
  probes.header_timeout_s = std::min(2.0, cfg.header_timeout_s);
  probes.reserve_header_timeout_s = probes.header_timeout_s;
  probes.refusal = refusal;
  admin_pool = std::make_unique<ConnectionPool>(probes);
  admin = std::make_unique<httplib::Server>();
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
  // API keys: a file that cannot be read leaves no way in, so it refuses the start as well
  // as the reload (the old keys keep serving).
  std::shared_ptr<const ApiKeys> new_keys;
  if (!cfg.api_keys_file.empty()) {
    try {
      new_keys = std::make_shared<const ApiKeys>(ApiKeys::load(cfg.api_keys_file));
      if (new_keys->size() == 0)
        log->warn("the API keys file '{}' holds no key: every data route answers 401",
                  cfg.api_keys_file);
    } catch (const std::exception& e) {
      load_error = e.what();
      log->error("{}: {}", startup ? "cannot start" : "reload refused", load_error);
      if (!startup) metrics.policy_reload(false);
      return false;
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
    keys = new_keys;
  }
  metrics.policies_loaded = static_cast<int>(reg->names().size());
  if (!startup) metrics.policy_reload(true);
  log->info("serving {} policies from '{}', {} scenarios from '{}'{}", reg->names().size(),
            cfg.policies_dir, sc->size(), cfg.scenarios_dir,
            new_keys ? ", " + std::to_string(new_keys->size()) + " API keys" : "");
  return true;
}

std::shared_ptr<const ApiKeys> Service::Impl::api_keys() const {
  std::lock_guard lock(state_mu);
  return keys;
}

Service::Service(ServerConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
Service::~Service() {
  if (!impl_) return;
  Impl& s = *impl_;
  if (s.admin_thread.joinable()) {
    s.stop_admin();
    s.admin_thread.join();
  }
  // A socket bound but never served (shut down before run()) is closed here; once httplib's
  // listen loop ran, stop() closed it.
  if (!s.run_started && s.listen_fd >= 0) ::close(s.listen_fd);
  if (!s.run_started && s.admin_listen_fd >= 0) ::close(s.admin_listen_fd);
}

void Service::Impl::stop_admin() {
  if (!admin || !admin_thread.joinable()) return;
  const auto give_up = Clock::now() + std::chrono::seconds(5);
  while (!admin->is_running() && Clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  admin->stop();
}

namespace {

void write_port_file(const std::string& path, int port) {
  if (path.empty()) return;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << port << "\n";
  }
  std::filesystem::rename(tmp, path);
}

int bind_server(httplib::Server& svr, const std::string& host, int port) {
  if (port == 0) {
    port = svr.bind_to_any_port(host);
    if (port < 0) throw std::runtime_error("cannot bind " + host + " on any port");
  } else if (!svr.bind_to_port(host, port)) {
    throw std::runtime_error("cannot bind " + host + ":" + std::to_string(port) +
                             " (in use, or not permitted)");
  }
  return port;
}

}  // namespace

int Service::bind() {
  Impl& s = *impl_;
  const int port = bind_server(*s.svr, s.cfg.host, s.cfg.port);
  // httplib listens with a backlog of 5; listen() again raises it (Linux allows this).
  if (s.listen_fd >= 0) ::listen(s.listen_fd, s.cfg.listen_backlog);
  s.port = port;
  if (s.admin) s.admin_port = bind_server(*s.admin, s.cfg.admin_host, s.cfg.admin_port);
  write_port_file(s.cfg.port_file, port);
  if (s.admin) write_port_file(s.cfg.admin_port_file, s.admin_port);
  s.log->info(
      "listening on {}{}:{} (up to {} connections + {} for health, {} solver workers, "
      "queue {}){}",
      s.cfg.tls_cert.empty() ? "http://" : "https://", s.cfg.host, port, s.cfg.max_connections,
      s.cfg.health_reserve, s.cfg.solver_workers, s.cfg.solver_queue,
      s.admin ? "; admin on " + s.cfg.admin_host + ":" + std::to_string(s.admin_port)
              : std::string());
  return port;
}

bool Service::run() {
  {
    std::lock_guard lock(impl_->run_mu);
    if (impl_->stopped) return true;  // shut down before it started
    impl_->run_started = true;
  }
  if (impl_->admin)
    impl_->admin_thread = std::thread([this] {
      if (!impl_->admin->listen_after_bind()) impl_->log->error("the admin listener failed");
    });
  impl_->metrics.ready = true;
  const bool ok = impl_->svr->listen_after_bind();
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
    while (!s.svr->is_running() && Clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    s.svr->stop();
    const auto until = Clock::now() + std::chrono::microseconds(
                                          static_cast<long long>(s.cfg.drain_timeout_s * 1e6));
    while (s.metrics.requests_in_flight > 0 && Clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    left = s.metrics.requests_in_flight;
    if (left > 0) s.log->warn("drain timeout with {} requests in flight", left);
    s.stop_admin();  // probes are answered (readiness failing) until the drain ends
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
  // The admin port when there is one (plain HTTP); else the data port, over TLS if it has it
  // (not verified: the probe asks its own machine).
  const bool admin = config.admin_port > 0;
  std::string host = admin && !config.admin_host.empty() ? config.admin_host : config.host;
  if (host == "0.0.0.0") host = "127.0.0.1";
  if (host == "::") host = "::1";
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  const bool tls = !admin && !config.tls_cert.empty();
  httplib::Client cli((tls ? "https://" : "http://") + host + ":" +
                      std::to_string(admin ? config.admin_port : config.port));
  if (tls) cli.enable_server_certificate_verification(false);
  const auto sec = static_cast<time_t>(timeout_ms / 1000);
  const auto usec = static_cast<time_t>((timeout_ms % 1000) * 1000);
  cli.set_connection_timeout(sec, usec);
  cli.set_read_timeout(sec, usec);
  const auto res = cli.Get(path.empty() ? "/readyz" : path);
  return res && res->status == 200 ? 0 : 1;
}

}  // namespace hetuav::server

#include "hetuav/server/config.hpp"

#include <CLI/CLI.hpp>
#include <stdexcept>

namespace hetuav::server {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("server config: " + what);
}

}  // namespace

void ServerConfig::validate() const {
  require(!host.empty(), "host must not be empty");
  require(port >= 0 && port <= 65535, "port must be in [0, 65535]");
  require(http_threads >= 2 && http_threads <= 4096, "http_threads must be in [2, 4096]");
  require(solver_workers >= 1 && solver_workers <= 256, "solver_workers must be in [1, 256]");
  require(inference_threads >= 1 && inference_threads <= 64,
          "inference_threads must be in [1, 64]");
  require(solver_queue >= 0 && solver_queue <= 4096, "solver_queue must be in [0, 4096]");
  require(http_threads >= solver_workers + solver_queue + 2,
          "http_threads must be at least solver_workers + solver_queue + 2, so that health "
          "checks are served while every solve slot is taken");
  require(max_queue_wait_ms >= 0.0 && max_queue_wait_ms <= 600e3,
          "max_queue_wait_ms must be in [0, 600000]");
  require(max_body_bytes >= 1024 && max_body_bytes <= (std::size_t{1} << 30),
          "max_body_bytes must be in [1024, 2^30]");
  require(max_deadline_ms > 0.0 && max_deadline_ms <= 3.6e6,
          "max_deadline_ms must be in (0, 3.6e6]");
  require(read_timeout_s >= 1 && read_timeout_s <= 3600, "read_timeout_s must be in [1, 3600]");
  require(write_timeout_s >= 1 && write_timeout_s <= 3600, "write_timeout_s must be in [1, 3600]");
  require(keepalive_timeout_s >= 1 && keepalive_timeout_s <= 3600,
          "keepalive_timeout_s must be in [1, 3600]");
  require(keepalive_max_requests >= 1, "keepalive_max_requests must be at least 1");
  require(drain_grace_ms >= 0.0 && drain_grace_ms <= 600e3,
          "drain_grace_ms must be in [0, 600000]");
  require(drain_timeout_s >= 0.0 && drain_timeout_s <= 3600.0,
          "drain_timeout_s must be in [0, 3600]");
  require(listen_backlog >= 1 && listen_backlog <= 65535, "listen_backlog must be in [1, 65535]");
  require(log_level == "trace" || log_level == "debug" || log_level == "info" ||
              log_level == "warn" || log_level == "error" || log_level == "off",
          "log_level must be one of trace, debug, info, warn, error, off");
}

void add_server_options(CLI::App& app, ServerConfig& c) {
  auto opt = [&](const char* flag, auto& field, const char* env, const char* help) {
    app.add_option(flag, field, help)->envname(env)->capture_default_str();
  };
  opt("--host", c.host, "HETUAV_HOST", "Address to bind");
  opt("--port", c.port, "HETUAV_PORT", "Port (0: any free port, see --port-file)");
  opt("--port-file", c.port_file, "HETUAV_PORT_FILE", "Write the bound port to this file");
  opt("--policies", c.policies_dir, "HETUAV_POLICIES_DIR", "Directory of policy files");
  opt("--scenarios", c.scenarios_dir, "HETUAV_SCENARIOS_DIR", "Directory of scenario files");
  opt("--http-threads", c.http_threads, "HETUAV_HTTP_THREADS",
      "HTTP worker threads (bounds open connections)");
  opt("--solver-workers", c.solver_workers, "HETUAV_SOLVER_WORKERS",
      "Concurrent Ipopt-based solves (s2dc, direct)");
  opt("--inference-threads", c.inference_threads, "HETUAV_INFERENCE_THREADS",
      "Threads one /v1/plan spreads its UAVs over (1: serial)");
  opt("--solver-queue", c.solver_queue, "HETUAV_SOLVER_QUEUE",
      "Solves that may wait for a worker; more get 503 at once");
  opt("--max-queue-wait-ms", c.max_queue_wait_ms, "HETUAV_MAX_QUEUE_WAIT_MS",
      "Longest wait for a solver worker before 503");
  opt("--max-body-bytes", c.max_body_bytes, "HETUAV_MAX_BODY_BYTES", "Largest request body");
  opt("--max-deadline-ms", c.max_deadline_ms, "HETUAV_MAX_DEADLINE_MS",
      "Default and cap of options.deadline_ms");
  opt("--read-timeout-s", c.read_timeout_s, "HETUAV_READ_TIMEOUT_S", "Read timeout");
  opt("--write-timeout-s", c.write_timeout_s, "HETUAV_WRITE_TIMEOUT_S", "Write timeout");
  opt("--keepalive-timeout-s", c.keepalive_timeout_s, "HETUAV_KEEPALIVE_TIMEOUT_S",
      "Idle keep-alive timeout");
  opt("--keepalive-max-requests", c.keepalive_max_requests, "HETUAV_KEEPALIVE_MAX_REQUESTS",
      "Requests per keep-alive connection");
  opt("--drain-grace-ms", c.drain_grace_ms, "HETUAV_DRAIN_GRACE_MS",
      "SIGTERM: time between failing readiness and draining");
  opt("--drain-timeout-s", c.drain_timeout_s, "HETUAV_DRAIN_TIMEOUT_S",
      "SIGTERM: longest wait for in-flight requests");
  opt("--listen-backlog", c.listen_backlog, "HETUAV_LISTEN_BACKLOG", "Listen backlog");
  opt("--log-level", c.log_level, "HETUAV_LOG_LEVEL", "trace|debug|info|warn|error|off");
  app.add_flag("!--no-access-log", c.access_log, "Do not log each request")
      ->envname("HETUAV_ACCESS_LOG");
}

}  // namespace hetuav::server

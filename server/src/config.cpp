#include "hetuav/server/config.hpp"

#include <CLI/CLI.hpp>
#include <cmath>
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
  require(http_threads >= 1 && http_threads <= 4096, "http_threads must be in [1, 4096]");
  require(max_connections >= 1 && max_connections <= 65536,
          "max_connections must be in [1, 65536]");
  require(http_threads <= max_connections, "http_threads must not exceed max_connections");
  require(health_reserve >= 0 && health_reserve <= 1024, "health_reserve must be in [0, 1024]");
  require(header_timeout_s >= 0.1 && header_timeout_s <= 3600.0,
          "header_timeout_s must be in [0.1, 3600]");
  require(body_timeout_s >= 0.1 && body_timeout_s <= 3600.0,
          "body_timeout_s must be in [0.1, 3600]");
  require(min_body_rate >= 1.0 && std::isfinite(min_body_rate),
          "min_body_rate must be at least 1 byte/s");
  require(solver_workers >= 1 && solver_workers <= 256, "solver_workers must be in [1, 256]");
  require(solve_threads >= 1 && solve_threads <= 64, "solve_threads must be in [1, 64]");
  require(plan_concurrency >= -1 && plan_concurrency <= 4096,
          "plan_concurrency must be -1 (one per core), 0 (no limit) or in [1, 4096]");
  require(inference_threads >= 1 && inference_threads <= 64,
          "inference_threads must be in [1, 64]");
  require(solver_queue >= 0 && solver_queue <= 4096, "solver_queue must be in [0, 4096]");
  require(max_connections >= solver_workers + solver_queue + 2,
          "max_connections must be at least solver_workers + solver_queue + 2, so that health "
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
  require(admin_port >= -1 && admin_port <= 65535, "admin_port must be -1 (none) or in [0, 65535]");
  require(admin_port <= 0 || admin_port != port, "admin_port must differ from port");
  require(tls_cert.empty() == tls_key.empty(), "tls_cert and tls_key go together");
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
      "Connection threads kept when idle (the pool grows to --max-connections)");
  opt("--max-connections", c.max_connections, "HETUAV_MAX_CONNECTIONS",
      "Connections served at once (beyond: the health reserve, then 503 and close)");
  opt("--health-reserve", c.health_reserve, "HETUAV_HEALTH_RESERVE",
      "Connections beyond --max-connections for /livez, /readyz and /metrics only");
  opt("--header-timeout-s", c.header_timeout_s, "HETUAV_HEADER_TIMEOUT_S",
      "Total time to receive a request's headers");
  opt("--body-timeout-s", c.body_timeout_s, "HETUAV_BODY_TIMEOUT_S",
      "Time to receive a body, plus its length at --min-body-rate");
  opt("--min-body-rate", c.min_body_rate, "HETUAV_MIN_BODY_RATE",
      "Slowest accepted body upload, bytes per second");
  opt("--solver-workers", c.solver_workers, "HETUAV_SOLVER_WORKERS",
      "Concurrent Ipopt-based solves (s2dc, direct)");
  opt("--solve-threads", c.solve_threads, "HETUAV_SOLVE_THREADS",
      "Threads one s2dc or direct solve spreads its starts over (1: serial)");
  opt("--inference-threads", c.inference_threads, "HETUAV_INFERENCE_THREADS",
      "Threads one /v1/plan spreads its UAVs over (1: serial)");
  opt("--plan-concurrency", c.plan_concurrency, "HETUAV_PLAN_CONCURRENCY",
      "/v1/plan requests computed at once, the others wait in order (-1: one per core, 0: no "
      "limit)");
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
  opt("--admin-port", c.admin_port, "HETUAV_ADMIN_PORT",
      "Port for /livez, /readyz and /metrics on their own pool (-1: none, 0: any free port)");
  opt("--admin-host", c.admin_host, "HETUAV_ADMIN_HOST",
      "Address of the admin port (empty: --host)");
  opt("--admin-port-file", c.admin_port_file, "HETUAV_ADMIN_PORT_FILE",
      "Write the bound admin port to this file");
  opt("--api-keys-file", c.api_keys_file, "HETUAV_API_KEYS_FILE",
      "Bearer API keys, one per line (sha256:<hex> for a key's hash); reloaded on SIGHUP");
  app.add_flag("--metrics-auth", c.metrics_auth,
               "Require an API key on /metrics of the data port too")
      ->envname("HETUAV_METRICS_AUTH");
  opt("--tls-cert", c.tls_cert, "HETUAV_TLS_CERT", "TLS certificate chain (PEM) of the data port");
  opt("--tls-key", c.tls_key, "HETUAV_TLS_KEY", "TLS private key (PEM) of the data port");
}

}  // namespace hetuav::server

// Configuration of hetuav-server: every knob with its documented default, a validate() that
// names the bad field, and the CLI11 flags + HETUAV_* environment variables that set it.
#pragma once

#include <cstddef>
#include <string>

namespace CLI {
class App;
}

namespace hetuav::server {

struct ServerConfig {
  std::string host = "127.0.0.1";  ///< address to bind
  int port = 8080;                 ///< 0: any free port (see port_file)
  std::string port_file;           ///< if set, the bound port is written here once listening
  std::string policies_dir;        ///< policy files (default: the shipped policies/)
  std::string scenarios_dir;       ///< named scenario files (default: the shipped scenarios/)

  /// Connections: each open connection is served by its own thread, from a pool that grows on
  /// demand to max_connections; http_threads of them are kept when idle (more exit after 30 s).
  int http_threads = 16;
  /// Connections served at once. It must exceed solver_workers + solver_queue so that health
  /// checks and /v1/plan are served while every solve slot is taken.
  int max_connections = 1024;
  /// Beyond max_connections, this many more connections may ask /livez, /readyz or /metrics
  /// (anything else: 503 too_many_connections) with a 1 s header deadline; a connection beyond
  /// those gets 503 too_many_connections at once, without a thread, and is closed.
  int health_reserve = 16;
  /// Total time to receive a request's headers, from the connection's accept (or from the
  /// first byte of a keep-alive connection's next request); past it the connection is closed,
  /// however steadily it dribbles.
  double header_timeout_s = 5.0;
  /// Time to receive a request's body: this plus Content-Length / min_body_rate.
  double body_timeout_s = 5.0;
  double min_body_rate = 65536.0;  ///< bytes per second
  /// Concurrent Ipopt-based solves (s2dc, direct). Each spreads its starts over solve_threads
  /// threads (process-wide helpers; a solve that finds them busy runs serially), and Ipopt
  /// solves that need MUMPS (KKT order above 1500) are serialised. Two workers with two
  /// threads each solve 13.0 paper-4uav slots per second on 2 cores at 4 concurrent clients
  /// where one worker solves 10.7, with the same single-request latency (scripts/loadtest,
  /// docs/performance.md). Scale with processes (replicas behind a proxy) beyond one machine.
  int solver_workers = 2;
  /// Threads one s2dc or direct solve spreads its starts over, its own included (1: serial;
  /// the helpers are process-wide, so concurrent solves share them).
  int solve_threads = 2;
  /// Threads one /v1/plan spreads its UAVs over (the request's own thread included; 1: serial).
  /// One request at a time uses the helpers; concurrent plans run on their own threads.
  int inference_threads = 2;
  /// /v1/plan requests computed at once; more wait in arrival order (-1: one per core; 0: no
  /// limit). Inference is CPU-bound: beyond the cores, running more at once only lengthens the
  /// tail.
  int plan_concurrency = -1;
  /// Solves allowed to wait for a worker; beyond that a request gets 503 at once.
  int solver_queue = 4;
  /// Longest wait for a worker (also at most half of the request's deadline), then 503.
  double max_queue_wait_ms = 5000.0;
  /// Largest request body (Content-Length); larger gets 413 before the body is read.
  std::size_t max_body_bytes = 8u << 20;
  /// Cap and default of options.deadline_ms for /v1/precode.
  double max_deadline_ms = 10000.0;
  int read_timeout_s = 5;       ///< per read of a request (headers or body)
  int write_timeout_s = 5;      ///< per write of a response
  int keepalive_timeout_s = 5;  ///< idle keep-alive connection lifetime
  int keepalive_max_requests = 1000;
  /// SIGTERM: readiness fails at once; after drain_grace_ms (time for a load balancer to see
  /// it) the listener closes and keep-alive connections end after their current request (no new
  /// request is admitted); the admitted ones are answered (waited for up to drain_timeout_s,
  /// logged beyond), then the server exits 0.
  double drain_grace_ms = 0.0;
  double drain_timeout_s = 30.0;
  int listen_backlog = 1024;
  std::string log_level = "info";  ///< trace, debug, info, warn, error, off
  bool access_log = true;

  /// The admin port: /livez, /readyz and /metrics only, on a pool of its own (8 connections),
  /// for probes and scraping whatever the data port carries. -1: none; 0: any free port.
  int admin_port = -1;
  std::string admin_host;       ///< address of the admin port (empty: host)
  std::string admin_port_file;  ///< if set, the admin port is written here once bound

  /// Bearer API keys: one per line; `sha256:<64 hex>` holds a key's SHA-256, any other line is
  /// the key itself (blank lines and lines starting with # are skipped). Empty: no
  /// authentication. Reloaded on SIGHUP. /livez and /readyz stay open; /metrics too unless
  /// metrics_auth.
  std::string api_keys_file;
  bool metrics_auth = false;
  /// TLS on the data port (PEM files; both or neither). The admin port stays plain HTTP.
  std::string tls_cert, tls_key;

  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Registers every field as a flag with its HETUAV_* environment variable (flag wins).
void add_server_options(CLI::App& app, ServerConfig& config);

}  // namespace hetuav::server

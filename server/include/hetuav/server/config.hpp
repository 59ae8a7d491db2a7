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

  /// HTTP worker threads. A keep-alive connection holds a thread while it is open, so this
  /// bounds concurrent connections; it must exceed solver_workers + solver_queue so that
  /// health checks and /v1/plan are served while every solve slot is taken.
  int http_threads = 32;
  /// Concurrent Ipopt-based solves (s2dc, direct). Each already spreads its starts over two
  /// threads (one process-wide helper; a solve that finds it busy runs serially), and Ipopt
  /// solves that need MUMPS (KKT order above 1500) are serialised. Scale with processes
  /// (replicas behind a proxy) beyond one machine.
  int solver_workers = 1;
  /// Threads one /v1/plan spreads its UAVs over (the request's own thread included; 1: serial).
  /// One request at a time uses the helpers; concurrent plans run on their own threads.
  int inference_threads = 2;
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

  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Registers every field as a flag with its HETUAV_* environment variable (flag wins).
void add_server_options(CLI::App& app, ServerConfig& config);

}  // namespace hetuav::server

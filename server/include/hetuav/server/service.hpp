// hetuav-server: the HTTP service over the api mapping (routes of docs/api.md and
// openapi.yaml). httplib stays inside the implementation.
#pragma once

#include <memory>
#include <string>

#include "hetuav/server/config.hpp"

namespace hetuav::server {

class Service {
 public:
  /// Loads policies and scenarios (files that fail are skipped and logged); throws
  /// std::invalid_argument for a bad configuration.
  explicit Service(ServerConfig config);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  /// Binds the listening socket; returns the port (throws std::runtime_error on failure).
  int bind();
  /// Serves until shutdown() completes (call bind() first). Returns false on a listen error.
  bool run();
  /// Fails readiness, waits for in-flight requests (bounded by the drain timeout) and stops
  /// the listener. Safe from any thread, idempotent. Returns the requests still in flight when
  /// the drain timeout ended it (0 once drained; a later call returns 0).
  int shutdown();
  /// Reloads policies and scenarios atomically: all files must load, otherwise nothing
  /// changes and false is returned (the old set keeps serving).
  bool reload();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Health probe for containers: GET http://<host>:<port><path> (0.0.0.0 / :: probe loopback)
/// and return 0 when it answers 200, 1 otherwise (within timeout_ms).
int probe(const ServerConfig& config, const std::string& path, int timeout_ms = 2000);

}  // namespace hetuav::server

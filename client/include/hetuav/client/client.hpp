// hetuav client library: typed calls for every route of the service, its own result type (no
// exceptions cross the network boundary), timeouts, keep-alive connection reuse, retries with
// jittered exponential backoff on connection errors and 503 (honouring Retry-After), request ids.
//
// Every hetuav route is a pure function of its request, so retrying a POST is safe.
// A Client is not thread-safe: use one per thread (each keeps its own connection).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "hetuav/api/client_json.hpp"
#include "hetuav/model/rates.hpp"
#include "hetuav/model/scenario.hpp"
#include "hetuav/precoding/precoder.hpp"

namespace hetuav::client {

struct ClientOptions {
  std::string base_url = "http://127.0.0.1:8080";  ///< http://host:port or https://host:port
  /// Sent as `Authorization: Bearer <key>` on every request (empty: none). Never logged.
  std::string api_key;
  /// https: the CA certificates (PEM file) the server's certificate is verified against (empty:
  /// the system's). The host name or address of base_url must match the certificate.
  std::string ca_cert_file;
  bool verify_tls = true;  ///< https: false skips the verification (tests, never production)
  double connect_timeout_s = 2.0;
  double read_timeout_s = 60.0;  ///< per response (precode can take seconds)
  double write_timeout_s = 10.0;
  int max_attempts = 4;              ///< first try + retries, for connection errors and 503
  double backoff_initial_ms = 50.0;  ///< first retry delay; doubles, with full jitter
  double backoff_max_ms = 2000.0;
  double max_retry_after_s = 30.0;  ///< a longer Retry-After ends the retries instead
  double retry_budget_s = 60.0;     ///< no retry starts after this much time in one call
  std::string request_id_prefix = "hetuav-client";
  std::uint64_t jitter_seed = 0;  ///< 0: from the clock
  void validate() const;          ///< throws std::invalid_argument naming the field
};

struct ClientError {
  enum class Kind {
    kConnection,  ///< could not connect, or the connection broke (after every retry)
    kTimeout,     ///< no response within read_timeout_s
    kSaturated,   ///< 503 on every attempt (or a Retry-After beyond max_retry_after_s)
    kHttp,        ///< a 4xx/5xx answer (code/pointer/detail from its problem body)
    kProtocol,    ///< a 2xx answer the client could not read
  };
  Kind kind = Kind::kConnection;
  int status = 0;  ///< HTTP status (0: none received)
  std::string code, pointer, detail;
  int attempts = 0;
  std::string request_id;
  /// One line for people: what failed, where, after how many attempts.
  std::string message() const;
};

template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}            // NOLINT: implicit by design
  Result(ClientError error) : v_(std::move(error)) {}  // NOLINT
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  /// The value; std::logic_error if this is an error (check ok() first).
  const T& value() const& {
    if (!ok()) throw std::logic_error("hetuav::client::Result: " + error().message());
    return std::get<0>(v_);
  }
  T&& value() && {
    if (!ok()) throw std::logic_error("hetuav::client::Result: " + error().message());
    return std::get<0>(std::move(v_));
  }
  const ClientError& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, ClientError> v_;
};

/// What /v1/evaluate answers.
struct EvaluateReply {
  double objective_bps_hz = 0.0, sum_secrecy_bps_hz = 0.0;
  double power_violation = 0.0, common_violation_bps_hz = 0.0;
  bool feasible = false;
  int served = 0;
  std::vector<double> gt_secrecy_bps_hz;
};

/// Counters of one client (for harness reports).
struct ClientStats {
  std::uint64_t requests = 0, retries = 0, saturated = 0, connection_errors = 0;
};

class Client {
 public:
  explicit Client(ClientOptions options = {});
  ~Client();
  Client(Client&&) noexcept;
  Client& operator=(Client&&) noexcept;

  /// S2DC (or another method's) precoders for a problem built by make_problem.
  Result<PrecodeReport> precode(const PrecodingProblem& problem, const std::string& method = "s2dc",
                                const MethodOptions& options = {},
                                const Precoders* warm_start = nullptr);
  Result<EvaluateReply> evaluate(const PrecodingProblem& problem, const Precoders& precoders);
  Result<api::PlanReply> plan(const api::PlanRequest& request);
  /// The policies the service serves (GET /v1/policies).
  Result<std::vector<api::PolicyInfo>> policies();
  /// A named scenario (GET /v1/scenarios/{name}), as the core type.
  Result<Scenario> scenario(const std::string& name);
  /// true when the server answers 200 (false for 503: draining).
  Result<bool> live();
  Result<bool> ready();
  Result<std::string> metrics();

  /// Any route, with the same retries: POST `body` (JSON text; GET when null); the 2xx body as
  /// text.
  Result<std::string> call(const std::string& method, const std::string& path,
                           const std::string* body);

  const ClientStats& stats() const;
  const ClientOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The environment's Precoder backed by the service: each precode() is a /v1/precode call.
/// The Precoder interface has no error channel, so a failed call throws RemoteError (with the
/// ClientError) for the harness to report.
class RemoteError : public std::runtime_error {
 public:
  explicit RemoteError(ClientError e) : std::runtime_error(e.message()), error_(std::move(e)) {}
  const ClientError& error() const { return error_; }

 private:
  ClientError error_;
};

class RemotePrecoder final : public Precoder {
 public:
  RemotePrecoder(std::shared_ptr<Client> client, std::string method, MethodOptions options = {});
  std::string_view name() const override { return method_; }
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) override;

 private:
  std::shared_ptr<Client> client_;
  std::string method_;
  MethodOptions options_;
};

}  // namespace hetuav::client

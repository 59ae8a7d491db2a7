#include "hetuav/client/client.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <stdexcept>
#include <thread>

#include "hetuav/api/errors.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/scenario_json.hpp"

// Last: <resolv.h>, which httplib pulls in, defines the macro _res that Eigen uses as a name.
#include <httplib.h>

namespace hetuav::client {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("client options: " + what);
}

struct Url {
  bool tls = false;
  std::string host;
  int port = 80;
  /// scheme://host:port, as httplib's client takes it ([v6] in brackets).
  std::string origin() const {
    const std::string h = host.find(':') != std::string::npos ? "[" + host + "]" : host;
    return (tls ? "https://" : "http://") + h + ":" + std::to_string(port);
  }
};

Url parse_url(const std::string& url) {
  const bool tls = url.rfind("https://", 0) == 0;
  require(tls || url.rfind("http://", 0) == 0,
          "base_url must start with http:// or https:// (got '" + url + "')");
  std::string rest = url.substr(tls ? 8 : 7);
  if (const auto slash = rest.find('/'); slash != std::string::npos) {
    require(rest.substr(slash).find_first_not_of('/') == std::string::npos,
            "base_url must not have a path (got '" + url + "')");
    rest = rest.substr(0, slash);
  }
  Url u;
  u.tls = tls;
  u.port = tls ? 443 : 80;
  std::string port;
  if (!rest.empty() && rest.front() == '[') {  // [v6]:port
    const auto close = rest.find(']');
    require(close != std::string::npos, "unterminated IPv6 address in base_url '" + url + "'");
    u.host = rest.substr(1, close - 1);
    if (close + 1 < rest.size()) {
      require(rest[close + 1] == ':', "bad base_url '" + url + "'");
      port = rest.substr(close + 2);
    }
  } else if (const auto colon = rest.find(':'); colon != std::string::npos) {
    u.host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  } else {
    u.host = rest;
  }
  if (!port.empty()) {
    require(port.size() <= 5 && std::all_of(port.begin(), port.end(),
                                            [](unsigned char c) { return std::isdigit(c); }),
            "bad port in base_url '" + url + "'");
    u.port = std::stoi(port);
  }
  require(!u.host.empty(), "base_url has no host ('" + url + "')");
  require(u.port > 0 && u.port <= 65535, "port out of range in base_url '" + url + "'");
  return u;
}

std::pair<time_t, time_t> split(double s) {
  const auto sec = static_cast<time_t>(std::floor(s));
  return {sec, static_cast<time_t>((s - static_cast<double>(sec)) * 1e6)};
}

const char* kind_name(ClientError::Kind k) {
  switch (k) {
    case ClientError::Kind::kConnection:
      return "connection error";
    case ClientError::Kind::kTimeout:
      return "timeout";
    case ClientError::Kind::kSaturated:
      return "server saturated";
    case ClientError::Kind::kHttp:
      return "HTTP error";
    case ClientError::Kind::kProtocol:
      return "unreadable response";
  }
  return "error";
}

}  // namespace

void ClientOptions::validate() const {
  parse_url(base_url);
  require(connect_timeout_s > 0 && connect_timeout_s <= 600,
          "connect_timeout_s must be in (0, 600]");
  require(read_timeout_s > 0 && read_timeout_s <= 3600, "read_timeout_s must be in (0, 3600]");
  require(write_timeout_s > 0 && write_timeout_s <= 3600, "write_timeout_s must be in (0, 3600]");
  require(max_attempts >= 1 && max_attempts <= 100, "max_attempts must be in [1, 100]");
  require(backoff_initial_ms >= 0 && backoff_initial_ms <= backoff_max_ms,
          "backoff_initial_ms must be in [0, backoff_max_ms]");
  require(backoff_max_ms <= 600e3, "backoff_max_ms must be at most 600000");
  require(max_retry_after_s >= 0 && max_retry_after_s <= 3600,
          "max_retry_after_s must be in [0, 3600]");
  require(retry_budget_s >= 0 && retry_budget_s <= 86400, "retry_budget_s must be in [0, 86400]");
  require(api_key.find_first_of("\r\n") == std::string::npos,
          "api_key must not contain a line break");
  require(ca_cert_file.empty() || std::ifstream(ca_cert_file).good(),
          "ca_cert_file '" + ca_cert_file + "' cannot be read");
}

std::string ClientError::message() const {
  std::string m = kind_name(kind);
  if (status) m += " " + std::to_string(status);
  if (!code.empty()) m += " [" + code + "]";
  if (!pointer.empty()) m += " at " + pointer;
  if (!detail.empty()) m += ": " + detail;
  m += " (" + std::to_string(attempts) + (attempts == 1 ? " attempt" : " attempts");
  if (!request_id.empty()) m += ", request id " + request_id;
  return m + ")";
}

struct Client::Impl {
  ClientOptions opt;
  Url url;
  httplib::Client http;
  ClientStats stats;
  std::mt19937_64 rng;
  std::uint64_t counter = 0;
  std::string id_base;

  explicit Impl(ClientOptions o)
      : opt((o.validate(), std::move(o))), url(parse_url(opt.base_url)), http(url.origin()) {
    http.set_keep_alive(true);
    if (!opt.api_key.empty()) http.set_bearer_token_auth(opt.api_key.c_str());
    if (url.tls) {
      http.enable_server_certificate_verification(opt.verify_tls);
      if (!opt.ca_cert_file.empty()) http.set_ca_cert_path(opt.ca_cert_file.c_str());
    }
    // Headers and body go out in separate writes: without TCP_NODELAY, Nagle + the peer's
    // delayed ACK add ~40 ms to every POST.
    http.set_tcp_nodelay(true);
    const auto [cs, cu] = split(opt.connect_timeout_s);
    const auto [rs, ru] = split(opt.read_timeout_s);
    const auto [ws, wu] = split(opt.write_timeout_s);
    http.set_connection_timeout(cs, cu);
    http.set_read_timeout(rs, ru);
    http.set_write_timeout(ws, wu);
    rng.seed(opt.jitter_seed ? opt.jitter_seed
                             : static_cast<std::uint64_t>(Clock::now().time_since_epoch().count()));
    id_base = opt.request_id_prefix + "-" + std::to_string(::getpid()) + "-" +
              std::to_string(rng() % 100000) + "-";
  }

  Result<json> call_json(const std::string& method, const std::string& path, const json* body) {
    const std::string payload = body ? api::json_text(*body) : std::string();
    return call(method, path, body ? &payload : nullptr, false, nullptr);
  }

  double backoff_s(int retry) {
    const double cap =
        std::min(opt.backoff_max_ms, opt.backoff_initial_ms * std::pow(2.0, retry - 1)) / 1e3;
    return std::uniform_real_distribution<double>(0.0, cap)(rng);
  }

  // One route with retries: POST `body` (GET when null). A 2xx body is parsed as JSON, or
  // with raw_text kept as text in *text_out.
  Result<json> call(const std::string& method, const std::string& path, const std::string* body,
                    bool raw_text, std::string* text_out) {
    const auto start = Clock::now();
    const std::string rid = id_base + std::to_string(++counter);
    const httplib::Headers headers = {{"X-Request-Id", rid}};
    const std::string payload = body ? *body : std::string();
    ClientError err;
    err.request_id = rid;
    for (int attempt = 1;; ++attempt) {
      err.attempts = attempt;
      ++stats.requests;
      const auto t0 = Clock::now();
      httplib::Result res = method == "POST"
                                ? http.Post(path.c_str(), headers, payload, "application/json")
                                : http.Get(path.c_str(), headers);
      double wait = -1.0;  // < 0: do not retry
      if (!res) {
        const auto e = res.error();
        const double took = std::chrono::duration<double>(Clock::now() - t0).count();
        if (e == httplib::Error::Read && took >= opt.read_timeout_s * 0.99) {
          err.kind = ClientError::Kind::kTimeout;
          err.detail = "no response from " + opt.base_url + path + " within " +
                       std::to_string(opt.read_timeout_s) + " s";
        } else {
          ++stats.connection_errors;
          err.kind = ClientError::Kind::kConnection;
          err.detail = opt.base_url + path + ": " + httplib::to_string(e);
          // A certificate that does not verify will not verify on a retry either.
          if (e == httplib::Error::SSLServerVerification)
            err.detail += " (the server's certificate is not trusted: see ca_cert_file)";
          else
            wait = backoff_s(attempt);
        }
      } else if (res->status >= 200 && res->status < 300) {
        if (raw_text) {
          if (text_out) *text_out = res->body;
          return json(nullptr);
        }
        try {
          return api::parse_json(res->body);
        } catch (const std::exception& e) {
          err.kind = ClientError::Kind::kProtocol;
          err.status = res->status;
          err.detail = std::string("response body is not JSON: ") + e.what();
          return err;
        }
      } else {
        err.status = res->status;
        err.kind = ClientError::Kind::kHttp;
        err.code.clear();
        err.pointer.clear();
        err.detail.clear();
        try {
          const json p = json::parse(res->body);
          err.code = p.value("code", "");
          err.pointer = p.value("pointer", "");
          err.detail = p.value("detail", "");
        } catch (const std::exception&) {
          err.detail = res->body.substr(0, 200);
        }
        if (res->status == 503) {
          ++stats.saturated;
          err.kind = ClientError::Kind::kSaturated;
          double after = 0.0;
          const std::string ra = res->get_header_value("Retry-After");
          if (!ra.empty() &&
              std::all_of(ra.begin(), ra.end(), [](unsigned char c) { return std::isdigit(c); }))
            after = std::stod(ra);
          if (after <= opt.max_retry_after_s)
            wait = std::max(after, backoff_s(attempt)) +
                   std::uniform_real_distribution<double>(0.0, 0.1 * std::max(after, 0.05))(rng);
        }
      }
      const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
      if (wait < 0.0 || attempt >= opt.max_attempts || elapsed + wait > opt.retry_budget_s)
        return err;
      ++stats.retries;
      std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    }
  }
};

Client::Client(ClientOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
Client::~Client() = default;
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;
const ClientStats& Client::stats() const { return impl_->stats; }
const ClientOptions& Client::options() const { return impl_->opt; }

Result<std::string> Client::call(const std::string& method, const std::string& path,
                                 const std::string* body) {
  std::string text;
  auto r = impl_->call(method, path, body, true, &text);
  if (!r.ok()) return r.error();
  return text;
}

namespace {

template <class T, class F>
Result<T> then(Result<json>&& r, F&& f) {
  if (!r.ok()) return r.error();
  try {
    return f(std::move(r).value());
  } catch (const std::exception& e) {
    ClientError err;
    err.kind = ClientError::Kind::kProtocol;
    err.status = 200;
    err.detail = e.what();
    err.attempts = 1;
    return err;
  }
}

}  // namespace

Result<PrecodeReport> Client::precode(const PrecodingProblem& problem, const std::string& method,
                                      const MethodOptions& options, const Precoders* warm_start) {
  const json body = api::precode_request_json(problem, method, options, warm_start);
  return then<PrecodeReport>(impl_->call_json("POST", "/v1/precode", &body), [&](const json& j) {
    return api::parse_precode_response(j, problem);
  });
}

Result<EvaluateReply> Client::evaluate(const PrecodingProblem& problem,
                                       const Precoders& precoders) {
  const json body = api::evaluate_request_json(problem, precoders);
  return then<EvaluateReply>(impl_->call_json("POST", "/v1/evaluate", &body), [](const json& j) {
    EvaluateReply r;
    r.objective_bps_hz = j.at("objective_bps_hz").get<double>();
    r.sum_secrecy_bps_hz = j.at("sum_secrecy_bps_hz").get<double>();
    r.power_violation = j.at("power_violation").get<double>();
    r.common_violation_bps_hz = j.at("common_violation_bps_hz").get<double>();
    r.feasible = j.at("feasible").get<bool>();
    r.served = j.at("served").get<int>();
    for (const auto& g : j.at("gts")) r.gt_secrecy_bps_hz.push_back(g.at("secrecy_rate_bps_hz"));
    return r;
  });
}

Result<api::PlanReply> Client::plan(const api::PlanRequest& request) {
  const json body = api::plan_request_json(request);
  return then<api::PlanReply>(impl_->call_json("POST", "/v1/plan", &body),
                              [](const json& j) { return api::parse_plan_response(j); });
}

Result<std::vector<api::PolicyInfo>> Client::policies() {
  return then<std::vector<api::PolicyInfo>>(
      impl_->call_json("GET", "/v1/policies", nullptr),
      [](const json& j) { return api::parse_policies_response(j); });
}

Result<Scenario> Client::scenario(const std::string& name) {
  return then<Scenario>(impl_->call_json("GET", "/v1/scenarios/" + name, nullptr),
                        [](const json& j) { return api::scenario_from_json(j); });
}

Result<bool> Client::live() {
  auto r = impl_->call_json("GET", "/livez", nullptr);
  if (r.ok()) return true;
  if (r.error().status == 503) return false;
  return r.error();
}

Result<bool> Client::ready() {
  auto r = impl_->call_json("GET", "/readyz", nullptr);
  if (r.ok()) return true;
  if (r.error().kind == ClientError::Kind::kSaturated) return false;
  return r.error();
}

Result<std::string> Client::metrics() {
  std::string text;
  auto r = impl_->call("GET", "/metrics", nullptr, true, &text);
  if (!r.ok()) return r.error();
  return text;
}

RemotePrecoder::RemotePrecoder(std::shared_ptr<Client> client, std::string method,
                               MethodOptions options)
    : client_(std::move(client)), method_(std::move(method)), options_(options) {
  if (!client_) throw std::invalid_argument("RemotePrecoder: a client is required");
}

PrecodeReport RemotePrecoder::precode(const PrecodingProblem& problem,
                                      const Precoders* warm_start) {
  auto r = client_->precode(problem, method_, options_, warm_start);
  if (!r.ok()) throw RemoteError(r.error());
  return std::move(r).value();
}

}  // namespace hetuav::client

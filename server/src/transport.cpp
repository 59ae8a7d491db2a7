// The service's transport: timeouts and limits, the pre-routing checks that refuse a request
// before its body is read (framing, length, method, media type), problem bodies for httplib's
// own errors, and the access log.
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <optional>
#include <string_view>

#include "service_impl.hpp"

namespace hetuav::server {

using api::ApiError;
using api::ErrorCode;
using http::Clock;
using http::find_route;
using http::is_json_media_type;
using http::lower;
using http::request_id;
using http::RequestContext;
using http::RouteSpec;
using http::seconds_since;
using http::send_problem;
using http::send_problem_and_close;
using http::t_ctx;
using http::trim;
using nlohmann::json;

namespace {

// A request answered before its body is read: the problem, the rejection it counts as (if
// any), and whether the connection closes (it must when a body is left unread).
struct Refusal {
  ApiError error;
  bool close;
  const char* reason = nullptr;
};

// Body framing: whatever the route, a body we will not read ends the connection.
std::optional<Refusal> check_framing(const httplib::Request& req, std::size_t max_body,
                                     std::size_t& length) {
  if (req.has_header("Transfer-Encoding"))
    return Refusal{ApiError(ErrorCode::kLengthRequired, "",
                            "Transfer-Encoding bodies (chunked) are not accepted; send the body "
                            "with a Content-Length"),
                   true, "length_required"};
  if (!req.has_header("Content-Length")) return std::nullopt;
  // Differing Content-Length headers make the framing ambiguous (RFC 9112 6.3: an
  // unrecoverable error); identical repeats are one value.
  const std::string v = req.get_header_value("Content-Length");
  const std::size_t copies = req.get_header_value_count("Content-Length");
  for (std::size_t c = 1; c < copies; ++c)
    if (req.get_header_value("Content-Length", c) != v)
      return Refusal{ApiError(ErrorCode::kBadRequest, "", "conflicting Content-Length headers"),
                     true};
  if (v.empty() || v.size() > 19 ||
      !std::all_of(v.begin(), v.end(), [](unsigned char c) { return std::isdigit(c); }))
    return Refusal{ApiError(ErrorCode::kBadRequest, "", "Content-Length is not a number"), true};
  length = std::stoull(v);
  if (length > max_body)
    return Refusal{
        ApiError(ErrorCode::kPayloadTooLarge, "",
                 "the body has " + v + " bytes; the limit is " + std::to_string(max_body)),
        true, "payload_too_large"};
  return std::nullopt;
}

// The method, and a POST body's length, encoding and media type.
std::optional<Refusal> check_method_and_media(const httplib::Request& req, httplib::Response& res,
                                              const RouteSpec& route, bool has_body) {
  const bool is_get = req.method == "GET" || req.method == "HEAD";
  if ((route.post && req.method != "POST") || (!route.post && !is_get)) {
    res.set_header("Allow", route.methods);
    return Refusal{ApiError(ErrorCode::kMethodNotAllowed, "",
                            req.method + " is not allowed on " + route.path +
                                " (allowed: " + route.methods + ")"),
                   has_body};
  }
  // httplib does not read a GET's body: it would be parsed as the next request.
  if (!route.post && has_body)
    return Refusal{ApiError(ErrorCode::kBadRequest, "", req.method + " takes no body"), true};
  if (!route.post) return std::nullopt;
  if (!req.has_header("Content-Length"))
    return Refusal{ApiError(ErrorCode::kLengthRequired, "", "a POST body needs a Content-Length"),
                   true, "length_required"};
  const std::string enc = lower(trim(req.get_header_value("Content-Encoding")));
  if (req.has_header("Content-Encoding") && enc != "identity")
    return Refusal{ApiError(ErrorCode::kUnsupportedMediaType, "",
                            "Content-Encoding '" + enc + "' is not accepted; send identity JSON"),
                   true, "unsupported_media_type"};
  if (!is_json_media_type(req.get_header_value("Content-Type")))
    return Refusal{ApiError(ErrorCode::kUnsupportedMediaType, "",
                            "Content-Type must be application/json (charset utf-8), got '" +
                                req.get_header_value("Content-Type") + "'"),
                   true, "unsupported_media_type"};
  return std::nullopt;
}

// Who may use the route: a connection on the health reserve only a health route; with API
// keys, a data route needs one (`authorized`: the request has it).
std::optional<Refusal> check_access(const httplib::Request& req, httplib::Response& res,
                                    const RouteSpec& route, bool has_body, bool authorized) {
  if (ConnectionPool::on_reserve() && !route.health)
    return Refusal{ApiError(ErrorCode::kTooManyConnections, "",
                            "the connection limit is reached; only health routes are served on "
                            "this connection"),
                   true, "connection_limit"};
  if (authorized) return std::nullopt;
  const bool presented = req.has_header("Authorization");
  res.set_header("WWW-Authenticate", presented ? R"(Bearer realm="hetuav", error="invalid_token")"
                                               : R"(Bearer realm="hetuav")");
  return Refusal{ApiError(ErrorCode::kUnauthorized, "",
                          presented ? "the API key is not valid"
                                    : "this route needs an API key: Authorization: Bearer <key>"),
                 has_body, "unauthorized"};
}

}  // namespace

httplib::Server::HandlerResponse Service::Impl::pre_route(const httplib::Request& req,
                                                          httplib::Response& res) {
  t_ctx = RequestContext{};
  t_ctx.start = Clock::now();
  t_ctx.id = request_id(req);
  t_ctx.counted = true;
  metrics.requests_in_flight++;
  res.set_header("X-Request-Id", t_ctx.id);
  using HR = httplib::Server::HandlerResponse;
  ConnectionPool::headers_done(0);
  try {
    const RouteSpec* route = find_route(req.path);
    if (route) t_ctx.route = route->path;
    // A connection on the health reserve carries one request, whatever its route.
    if (ConnectionPool::on_reserve()) res.set_header("Connection", "close");
    std::size_t length = 0;
    std::optional<Refusal> refusal = check_framing(req, cfg.max_body_bytes, length);
    if (!refusal && length > 0) ConnectionPool::headers_done(length);
    if (!refusal && !route)
      refusal = Refusal{ApiError(ErrorCode::kNotFound, "", "no route " + req.path), length > 0};
    if (!refusal) refusal = check_access(req, res, *route, length > 0, authorized(req, *route));
    if (!refusal) refusal = check_method_and_media(req, res, *route, length > 0);
    if (!refusal) return HR::Unhandled;
    if (refusal->reason) metrics.rejection(refusal->reason);
    (refusal->close ? send_problem_and_close : send_problem)(res, refusal->error);
  } catch (const std::exception& e) {
    log->error("[{}] pre-routing: {}", t_ctx.id, e.what());
    send_problem_and_close(res, ApiError(ErrorCode::kInternal, "", "internal error"));
  }
  return HR::Handled;
}

// Fills a problem body for errors httplib produces itself (malformed request line, URI too
// long, ...). Our own responses already carry a body.
void Service::Impl::on_error(const httplib::Request&, httplib::Response& res) {
  if (!res.body.empty() || res.content_length_ > 0) return;
  ErrorCode code = ErrorCode::kBadRequest;
  if (res.status == 404) code = ErrorCode::kNotFound;
  if (res.status >= 500) code = ErrorCode::kInternal;
  std::string detail = "malformed HTTP request";
  if (res.status == 414) detail = "request URI too long";
  if (res.status == 416) detail = "Range requests are not supported";
  ApiError e(code, "", detail);
  json j = api::problem_json(e);
  j["status"] = res.status;
  // A request httplib could not read (malformed, or its headers timed out) leaves the
  // connection's framing unknown: it is closed after the answer.
  http::send_and_close(res, res.status, j, "application/problem+json");
}

void Service::Impl::on_logged(const httplib::Request& req, const httplib::Response& res) {
  try {
    const double secs = t_ctx.counted ? seconds_since(t_ctx.start) : 0.0;
    metrics.request(t_ctx.counted ? t_ctx.route : "other", res.status, secs);
    if (t_ctx.counted) metrics.requests_in_flight--;
    if (cfg.access_log)
      log->info("access id={} remote={} method={} path={} status={} bytes={} ms={:.3f}",
                t_ctx.id.empty() ? "-" : t_ctx.id, req.remote_addr, req.method,
                t_ctx.route == "other" ? "(other)" : req.path, res.status,
                res.body.size() + res.content_length_, secs * 1e3);
    if (res.status >= 500 && res.status != 503)
      log->error("id={} {} {} -> {}", t_ctx.id, req.method, req.path, res.status);
  } catch (...) {  // the logger must never throw into httplib
  }
  t_ctx = RequestContext{};
  ConnectionPool::response_done();
}

bool Service::Impl::authorized(const httplib::Request& req, const RouteSpec& route) const {
  const auto k = api_keys();
  if (!k) return true;
  if (route.health && (route.path != std::string_view("/metrics") || !cfg.metrics_auth))
    return true;
  const std::string token = bearer_token(req.get_header_value("Authorization"));
  return !token.empty() && k->accepts(token);
}

std::string Service::Impl::connection_metrics() const {
  struct Family {
    const char* name;
    const char* type;
    const char* help;
  };
  const ConnectionPool::Stats data = pool->stats();
  const ConnectionPool::Stats adm = admin_pool ? admin_pool->stats() : ConnectionPool::Stats{};
  std::string out;
  auto family = [&](const Family& f, auto value) {
    out +=
        std::string("# HELP ") + f.name + " " + f.help + "\n# TYPE " + f.name + " " + f.type + "\n";
    out += std::string(f.name) + "{port=\"data\"} " + std::to_string(value(data)) + "\n";
    if (admin_pool)
      out += std::string(f.name) + "{port=\"admin\"} " + std::to_string(value(adm)) + "\n";
  };
  using S = const ConnectionPool::Stats&;
  family({"hetuav_connections_open", "gauge", "Connections being served, each on its own thread."},
         [](S s) { return s.open; });
  family({"hetuav_connections_reserve_open", "gauge",
          "Connections on the health reserve (beyond --max-connections)."},
         [](S s) { return s.reserve_open; });
  family({"hetuav_connection_threads", "gauge", "Connection threads alive (busy or idle)."},
         [](S s) { return s.threads; });
  family({"hetuav_connections_accepted_total", "counter", "Connections accepted."},
         [](S s) { return s.accepted; });
  family({"hetuav_connections_refused_total", "counter",
          "Connections refused beyond the limit and the reserve (503 and close)."},
         [](S s) { return s.refused; });
  family({"hetuav_connections_evicted_total", "counter",
          "Connections closed at the limit to make room: the longest waiting for headers, or "
          "idle."},
         [](S s) { return s.evicted; });
  family({"hetuav_connection_header_timeouts_total", "counter",
          "Connections closed for not sending a request's headers in time."},
         [](S s) { return s.header_timeouts; });
  family({"hetuav_connection_headers_too_large_total", "counter",
          "Connections closed for request headers over the header budget (64 KiB)."},
         [](S s) { return s.headers_too_large; });
  family({"hetuav_connection_body_timeouts_total", "counter",
          "Connections closed for not sending a request's body in time."},
         [](S s) { return s.body_timeouts; });
  return out;
}

void Service::Impl::setup() {
  svr->new_task_queue = [this] { return pool->new_task_queue(); };
  svr->set_read_timeout(cfg.read_timeout_s, 0);
  svr->set_write_timeout(cfg.write_timeout_s, 0);
  svr->set_keep_alive_timeout(cfg.keepalive_timeout_s);
  svr->set_keep_alive_max_count(static_cast<size_t>(cfg.keepalive_max_requests));
  svr->set_tcp_nodelay(true);
  svr->set_payload_max_length(cfg.max_body_bytes);
  // SO_REUSEADDR only: no SO_REUSEPORT, so a second instance on the port fails to bind
  // instead of silently sharing it. The socket is remembered to raise the listen backlog.
  svr->set_socket_options([this](int fd) {
    int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    listen_fd = fd;
  });
  svr->set_pre_routing_handler(
      [this](const httplib::Request& req, httplib::Response& res) { return pre_route(req, res); });
  svr->set_error_handler(
      [this](const httplib::Request& req, httplib::Response& res) { on_error(req, res); });
  svr->set_exception_handler(
      [this](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        log->error("[{}] exception escaped a handler", t_ctx.id);
        send_problem(res, ApiError(ErrorCode::kInternal, "", "internal error"));
      });
  svr->set_logger(
      [this](const httplib::Request& req, const httplib::Response& res) { on_logged(req, res); });
  register_routes();
  if (admin) setup_admin();
}

void Service::Impl::setup_admin() {
  admin->new_task_queue = [this] { return admin_pool->new_task_queue(); };
  admin->set_read_timeout(cfg.read_timeout_s, 0);
  admin->set_write_timeout(cfg.write_timeout_s, 0);
  admin->set_keep_alive_timeout(cfg.keepalive_timeout_s);
  admin->set_tcp_nodelay(true);
  admin->set_payload_max_length(1024);
  admin->set_socket_options([this](int fd) {
    int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    admin_listen_fd = fd;
  });
  // Probes carry no body: anything but GET/HEAD of a health route is refused before a body.
  admin->set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
    ConnectionPool::headers_done(0);
    const RouteSpec* route = find_route(req.path);
    if (route && route->health && (req.method == "GET" || req.method == "HEAD"))
      return httplib::Server::HandlerResponse::Unhandled;
    send_problem_and_close(
        res, ApiError(route && route->health ? ErrorCode::kMethodNotAllowed : ErrorCode::kNotFound,
                      "", "the admin port serves GET /livez, /readyz, /metrics"));
    return httplib::Server::HandlerResponse::Handled;
  });
  admin->set_error_handler(
      [this](const httplib::Request& req, httplib::Response& res) { on_error(req, res); });
  admin->set_logger(
      [](const httplib::Request&, const httplib::Response&) { ConnectionPool::response_done(); });
  register_health(*admin);
}

}  // namespace hetuav::server

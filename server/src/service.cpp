#include "hetuav/server/service.hpp"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "admission.hpp"
#include "hetuav/api/errors.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/precode_json.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/runtime/worker_pool.hpp"
#include "metrics.hpp"

// Last: <resolv.h>, which httplib pulls in, defines the macro _res that Eigen uses as a name.
#include <httplib.h>

#ifndef HETUAV_POLICIES_DIR
#define HETUAV_POLICIES_DIR ""
#endif
#ifndef HETUAV_SCENARIOS_DIR
#define HETUAV_SCENARIOS_DIR ""
#endif

namespace hetuav::server {
namespace {

using Clock = std::chrono::steady_clock;
using api::ApiError;
using api::ErrorCode;
using nlohmann::json;

// What one request carries from pre-routing to the logger. httplib runs a request's handlers
// on one thread, so a thread-local is the request's context.
struct RequestContext {
  Clock::time_point start;
  std::string route = "other";
  std::string id;
  bool counted = false;
};
thread_local RequestContext t_ctx;

// A JSON response body: compact, and ending with a newline so that a shell prompt after
// `curl` starts on its own line (and line-oriented tools see one complete line).
std::string dump(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace) + '\n';
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// A caller's X-Request-Id is echoed when it is 1-128 characters of [A-Za-z0-9._:-]; otherwise
// a fresh 16-hex-digit id is generated.
std::string request_id(const httplib::Request& req) {
  const std::string given = req.get_header_value("X-Request-Id");
  const bool ok = !given.empty() && given.size() <= 128 &&
                  std::all_of(given.begin(), given.end(), [](unsigned char c) {
                    return std::isalnum(c) || c == '.' || c == '_' || c == ':' || c == '-';
                  });
  if (ok) return given;
  thread_local std::mt19937_64 rng{std::random_device{}()};
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(rng()));
  return buf;
}

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(dump(body), "application/json");
}

void send_problem(httplib::Response& res, const ApiError& e) {
  res.status = e.status();
  res.set_content(dump(api::problem_json(e)), "application/problem+json");
}

// Answers with a problem and closes the connection after the response: the request's body
// was not read, so the connection cannot carry another request. (httplib closes a connection
// whose content provider reports failure once the whole body has been written.)
void send_problem_and_close(httplib::Response& res, const ApiError& e) {
  res.status = e.status();
  res.set_header("Connection", "close");
  auto body = std::make_shared<std::string>(dump(api::problem_json(e)));
  res.set_content_provider(body->size(), "application/problem+json",
                           [body](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             sink.write(body->data() + offset, length);
                             return false;  // written in full; now end the connection
                           });
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

// application/json or application/<x>+json, with at most a utf-8 charset parameter.
bool is_json_media_type(const std::string& value) {
  const std::string v = lower(value);
  const auto semi = v.find(';');
  const std::string type = trim(v.substr(0, semi));
  const bool json_type =
      type == "application/json" || (type.rfind("application/", 0) == 0 && type.size() > 17 &&
                                     type.compare(type.size() - 5, 5, "+json") == 0);
  if (!json_type) return false;
  if (semi == std::string::npos) return true;
  std::string params = v.substr(semi + 1);
  std::size_t pos = 0;
  while (pos <= params.size()) {
    const auto next = params.find(';', pos);
    const std::string p = trim(params.substr(pos, next - pos));
    if (!p.empty()) {
      const auto eq = p.find('=');
      if (eq == std::string::npos) return false;
      const std::string key = trim(p.substr(0, eq));
      std::string val = trim(p.substr(eq + 1));
      if (val.size() >= 2 && val.front() == '"' && val.back() == '"')
        val = val.substr(1, val.size() - 2);
      if (key != "charset" || (val != "utf-8" && val != "utf8")) return false;
    }
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  return true;
}

struct RouteSpec {
  const char* path;
  const char* methods;  // Allow header
  bool post;
};

// The routes (templates; /v1/scenarios/{name} matched by prefix).
constexpr RouteSpec kRoutes[] = {
    {"/v1/precode", "POST", true},         {"/v1/plan", "POST", true},
    {"/v1/evaluate", "POST", true},        {"/v1/policies", "GET, HEAD", false},
    {"/v1/scenarios", "GET, HEAD", false}, {"/v1/scenarios/{name}", "GET, HEAD", false},
    {"/livez", "GET, HEAD", false},        {"/readyz", "GET, HEAD", false},
    {"/metrics", "GET, HEAD", false},
};

const RouteSpec* find_route(const std::string& path) {
  for (const auto& r : kRoutes)
    if (path == r.path) return &r;
  const std::string prefix = "/v1/scenarios/";
  if (path.size() > prefix.size() && path.compare(0, prefix.size(), prefix) == 0 &&
      path.find('/', prefix.size()) == std::string::npos)
    return &kRoutes[5];
  return nullptr;
}

}  // namespace

struct Service::Impl {
  ServerConfig cfg;
  httplib::Server svr;
  Metrics metrics;
  SolverGate gate;
  api::RequestLimits limits;
  std::shared_ptr<spdlog::logger> log;
  std::unique_ptr<WorkerPool> inference_pool;

  mutable std::mutex state_mu;
  std::shared_ptr<const api::PolicyRegistry> registry;
  std::shared_ptr<const std::map<std::string, json>> scenarios;

  std::atomic<int> listen_fd{-1};
  int port = -1;
  std::once_flag shutdown_once;
  std::mutex run_mu;
  bool run_started = false, stopped = false;
  std::atomic<bool> draining{false};

  explicit Impl(ServerConfig c) : cfg(std::move(c)), gate(cfg.solver_workers, cfg.solver_queue) {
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

  std::shared_ptr<const api::PolicyRegistry> policies() const {
    std::lock_guard lock(state_mu);
    return registry;
  }
  std::shared_ptr<const std::map<std::string, json>> scenario_set() const {
    std::lock_guard lock(state_mu);
    return scenarios;
  }

  // Loads policies and scenarios. At start-up a bad file is skipped (and logged); at reload
  // any bad file refuses the whole reload.
  bool load(bool startup) {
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

  // ---- handlers -------------------------------------------------------------------------

  using Fn = std::function<void(const httplib::Request&, httplib::Response&)>;

  // One catch-all around every handler: an API error is its problem; anything else is logged
  // and answered 500 without leaking its text.
  Fn guarded(Fn fn) {
    return [this, fn = std::move(fn)](const httplib::Request& req, httplib::Response& res) {
      try {
        fn(req, res);
      } catch (const ApiError& e) {
        send_problem(res, e);
      } catch (const json::exception& e) {
        log->error("[{}] json error: {}", t_ctx.id, e.what());
        send_problem(res,
                     ApiError(ErrorCode::kInvalidJson, "", "the body could not be read as JSON"));
      } catch (const std::exception& e) {
        log->error("[{}] internal error: {}", t_ctx.id, e.what());
        send_problem(res, ApiError(ErrorCode::kInternal, "",
                                   "internal error (request id " + t_ctx.id + ")"));
      }
    };
  }

  int retry_after_s() const {
    const double per = std::max(gate.mean_solve_seconds(), 0.1);
    const double wait = per * (gate.queued() + 1) / cfg.solver_workers;
    return std::clamp(static_cast<int>(std::ceil(wait)), 1, 60);
  }

  void precode(const httplib::Request& req, httplib::Response& res) {
    api::PrecodeRequest pr = api::parse_precode_request(api::parse_json(req.body), limits);
    double deadline =
        std::min(pr.options.deadline_ms.value_or(cfg.max_deadline_ms), cfg.max_deadline_ms);
    const bool ipopt = pr.method == "s2dc" || pr.method == "direct";
    std::optional<SolverGate::Slot> slot;
    if (ipopt) {
      const auto t0 = Clock::now();
      const double wait_ms = std::min(cfg.max_queue_wait_ms, deadline / 2);
      metrics.solves_queued++;
      const auto admit =
          gate.enter(t0 + std::chrono::microseconds(static_cast<long long>(wait_ms * 1e3)));
      metrics.solves_queued--;
      if (admit != SolverGate::Admit::kAdmitted) {
        const bool full = admit == SolverGate::Admit::kQueueFull;
        metrics.rejection(full ? "solver_queue_full" : "solver_queue_timeout");
        res.set_header("Retry-After", std::to_string(retry_after_s()));
        send_problem(res, ApiError(ErrorCode::kSaturated, "",
                                   full ? "every solver worker is busy and the queue is full; "
                                          "retry after the Retry-After delay"
                                        : "no solver worker became free within " +
                                              std::to_string(static_cast<int>(wait_ms)) +
                                              " ms; retry after the Retry-After delay"));
        return;
      }
      slot.emplace(gate);
      deadline = std::max(deadline - seconds_since(t0) * 1e3, 1.0);
    }
    pr.options.deadline_ms = deadline;
    const auto precoder = make_precoder(pr.method, pr.options);
    if (ipopt) metrics.solves_in_flight++;
    const auto t1 = Clock::now();
    PrecodeReport rep;
    try {
      rep = precoder->precode(pr.problem, pr.warm_start ? &*pr.warm_start : nullptr);
    } catch (...) {
      if (ipopt) metrics.solves_in_flight--;
      throw;
    }
    const double secs = seconds_since(t1);
    if (ipopt) {
      metrics.solves_in_flight--;
      gate.record_solve(secs);
    }
    metrics.solve(pr.method, std::string(to_string(rep.status)), rep.iterations, secs);
    send_json(res, 200, api::precode_response(pr, rep));
  }

  void plan(const httplib::Request& req, httplib::Response& res) {
    const api::PlanRequest pr = api::parse_plan_request(api::parse_json(req.body), limits);
    const auto reg = policies();
    json out = api::plan(*reg, pr, inference_pool.get());
    metrics.inference(out.value("inference_ms", 0.0) / 1e3);
    send_json(res, 200, out);
  }

  void evaluate(const httplib::Request& req, httplib::Response& res) {
    const api::EvaluateRequest er = api::parse_evaluate_request(api::parse_json(req.body), limits);
    send_json(res, 200, api::evaluate_response(er));
  }

  void scenario(const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.path.substr(std::string("/v1/scenarios/").size());
    const auto set = scenario_set();
    const auto it = set->find(name);
    if (it == set->end())
      throw ApiError(ErrorCode::kUnknownScenario, "", "no scenario named '" + name + "'");
    send_json(res, 200, it->second);
  }

  void scenario_list(httplib::Response& res) {
    json list = json::array();
    for (const auto& [name, s] : *scenario_set())
      list.push_back({{"name", name},
                      {"uavs", s.contains("uavs") ? s["uavs"].size() : 0},
                      {"gts", s.contains("gts") ? s["gts"].size() : 0},
                      {"eves", s.contains("eves") ? s["eves"].size() : 0}});
    send_json(res, 200, {{"scenarios", list}});
  }

  // ---- transport: pre-routing checks, errors, access log --------------------------------

  httplib::Server::HandlerResponse pre_route(const httplib::Request& req, httplib::Response& res) {
    t_ctx = RequestContext{};
    t_ctx.start = Clock::now();
    t_ctx.id = request_id(req);
    t_ctx.counted = true;
    metrics.requests_in_flight++;
    res.set_header("X-Request-Id", t_ctx.id);
    using HR = httplib::Server::HandlerResponse;
    try {
      const RouteSpec* route = find_route(req.path);
      if (route) t_ctx.route = route->path;
      const bool has_te = req.has_header("Transfer-Encoding");
      const bool has_len = req.has_header("Content-Length");
      // Body framing first: whatever the route, a body we will not read ends the connection.
      if (has_te) {
        metrics.rejection("length_required");
        send_problem_and_close(res, ApiError(ErrorCode::kLengthRequired, "",
                                             "Transfer-Encoding bodies (chunked) are not "
                                             "accepted; send the body with a Content-Length"));
        return HR::Handled;
      }
      std::size_t length = 0;
      if (has_len) {
        // Differing Content-Length headers make the framing ambiguous (RFC 9112 6.3: an
        // unrecoverable error); identical repeats are one value.
        const std::string v = req.get_header_value("Content-Length");
        const std::size_t copies = req.get_header_value_count("Content-Length");
        for (std::size_t c = 1; c < copies; ++c)
          if (req.get_header_value("Content-Length", c) != v) {
            send_problem_and_close(
                res, ApiError(ErrorCode::kBadRequest, "", "conflicting Content-Length headers"));
            return HR::Handled;
          }
        if (v.empty() || v.size() > 19 ||
            !std::all_of(v.begin(), v.end(), [](unsigned char c) { return std::isdigit(c); })) {
          send_problem_and_close(
              res, ApiError(ErrorCode::kBadRequest, "", "Content-Length is not a number"));
          return HR::Handled;
        }
        length = std::stoull(v);
        if (length > cfg.max_body_bytes) {
          metrics.rejection("payload_too_large");
          send_problem_and_close(res, ApiError(ErrorCode::kPayloadTooLarge, "",
                                               "the body has " + v + " bytes; the limit is " +
                                                   std::to_string(cfg.max_body_bytes)));
          return HR::Handled;
        }
      }
      if (!route) {
        (length > 0 ? send_problem_and_close : send_problem)(
            res, ApiError(ErrorCode::kNotFound, "", "no route " + req.path));
        return HR::Handled;
      }
      const bool is_get = req.method == "GET" || req.method == "HEAD";
      if ((route->post && req.method != "POST") || (!route->post && !is_get)) {
        res.set_header("Allow", route->methods);
        (length > 0 ? send_problem_and_close : send_problem)(
            res, ApiError(ErrorCode::kMethodNotAllowed, "",
                          req.method + " is not allowed on " + route->path +
                              " (allowed: " + route->methods + ")"));
        return HR::Handled;
      }
      if (route->post) {
        if (!has_len) {
          metrics.rejection("length_required");
          send_problem_and_close(
              res, ApiError(ErrorCode::kLengthRequired, "", "a POST body needs a Content-Length"));
          return HR::Handled;
        }
        const std::string enc = lower(trim(req.get_header_value("Content-Encoding")));
        if (req.has_header("Content-Encoding") && enc != "identity") {
          metrics.rejection("unsupported_media_type");
          send_problem_and_close(
              res, ApiError(ErrorCode::kUnsupportedMediaType, "",
                            "Content-Encoding '" + enc + "' is not accepted; send identity JSON"));
          return HR::Handled;
        }
        if (!is_json_media_type(req.get_header_value("Content-Type"))) {
          metrics.rejection("unsupported_media_type");
          send_problem_and_close(
              res, ApiError(ErrorCode::kUnsupportedMediaType, "",
                            "Content-Type must be application/json (charset utf-8), got '" +
                                req.get_header_value("Content-Type") + "'"));
          return HR::Handled;
        }
      }
    } catch (const std::exception& e) {
      log->error("[{}] pre-routing: {}", t_ctx.id, e.what());
      send_problem_and_close(res, ApiError(ErrorCode::kInternal, "", "internal error"));
      return HR::Handled;
    }
    return HR::Unhandled;
  }

  // Fills a problem body for errors httplib produces itself (malformed request line, URI too
  // long, ...). Our own responses already carry a body.
  void on_error(const httplib::Request&, httplib::Response& res) {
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
    res.set_content(dump(j), "application/problem+json");
  }

  void on_logged(const httplib::Request& req, const httplib::Response& res) {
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
  }

  void setup() {
    const int threads = cfg.http_threads;
    svr.new_task_queue = [threads] {
      return new httplib::ThreadPool(static_cast<size_t>(threads));
    };
    svr.set_read_timeout(cfg.read_timeout_s, 0);
    svr.set_write_timeout(cfg.write_timeout_s, 0);
    svr.set_keep_alive_timeout(cfg.keepalive_timeout_s);
    svr.set_keep_alive_max_count(static_cast<size_t>(cfg.keepalive_max_requests));
    svr.set_tcp_nodelay(true);
    svr.set_payload_max_length(cfg.max_body_bytes);
    // SO_REUSEADDR only: no SO_REUSEPORT, so a second instance on the port fails to bind
    // instead of silently sharing it. The socket is remembered to raise the listen backlog.
    svr.set_socket_options([this](int fd) {
      int yes = 1;
      ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      listen_fd = fd;
    });
    svr.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      return pre_route(req, res);
    });
    svr.set_error_handler(
        [this](const httplib::Request& req, httplib::Response& res) { on_error(req, res); });
    svr.set_exception_handler(
        [this](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
          log->error("[{}] exception escaped a handler", t_ctx.id);
          send_problem(res, ApiError(ErrorCode::kInternal, "", "internal error"));
        });
    svr.set_logger(
        [this](const httplib::Request& req, const httplib::Response& res) { on_logged(req, res); });

    svr.Post("/v1/precode", guarded([this](const auto& q, auto& s) { precode(q, s); }));
    svr.Post("/v1/plan", guarded([this](const auto& q, auto& s) { plan(q, s); }));
    svr.Post("/v1/evaluate", guarded([this](const auto& q, auto& s) { evaluate(q, s); }));
    svr.Get("/v1/policies", guarded([this](const auto&, auto& s) {
              send_json(s, 200, api::policies_json(*policies()));
            }));
    svr.Get("/v1/scenarios", guarded([this](const auto&, auto& s) { scenario_list(s); }));
    svr.Get(R"(/v1/scenarios/[^/]+)", guarded([this](const auto& q, auto& s) { scenario(q, s); }));
    svr.Get("/livez", [](const auto&, auto& s) { send_json(s, 200, {{"status", "ok"}}); });
    svr.Get("/readyz", [this](const auto&, auto& s) {
      if (!metrics.ready) {
        s.set_header("Retry-After", "1");
        send_problem(s, ApiError(ErrorCode::kShuttingDown, "", "the server is draining"));
        return;
      }
      send_json(s, 200,
                {{"status", "ready"},
                 {"policies", metrics.policies_loaded.load()},
                 {"solver_workers", cfg.solver_workers},
                 {"solves_in_flight", metrics.solves_in_flight.load()},
                 {"solves_queued", metrics.solves_queued.load()}});
    });
    svr.Get("/metrics", [this](const auto&, auto& s) {
      s.status = 200;
      s.set_content(metrics.render(), "text/plain; version=0.0.4; charset=utf-8");
    });
  }
};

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

// The routes: /v1/precode (admitted by the solver gate), /v1/plan, /v1/evaluate, policies,
// scenarios, health and metrics; one catch-all turns exceptions into problems.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/precode_json.hpp"
#include "service_impl.hpp"

namespace hetuav::server {

using api::ApiError;
using api::ErrorCode;
using http::Clock;
using http::seconds_since;
using http::send_json;
using http::send_problem;
using http::t_ctx;
using nlohmann::json;

void Service::Impl::register_routes() {
  svr->Post("/v1/precode", guarded([this](const auto& q, auto& s) { precode(q, s); }));
  svr->Post("/v1/plan", guarded([this](const auto& q, auto& s) { plan(q, s); }));
  svr->Post("/v1/evaluate", guarded([this](const auto& q, auto& s) { evaluate(q, s); }));
  svr->Get("/v1/policies", guarded([this](const auto&, auto& s) {
             send_json(s, 200, api::policies_json(*policies()));
           }));
  svr->Get("/v1/scenarios", guarded([this](const auto&, auto& s) { scenario_list(s); }));
  svr->Get(R"(/v1/scenarios/[^/]+)", guarded([this](const auto& q, auto& s) { scenario(q, s); }));
  register_health(*svr);
}

void Service::Impl::register_health(httplib::Server& on) {
  on.Get("/livez", [](const auto&, auto& s) { send_json(s, 200, {{"status", "ok"}}); });
  on.Get("/readyz", [this](const auto&, auto& s) { readiness(s); });
  on.Get("/metrics", [this](const auto&, auto& s) {
    s.status = 200;
    s.set_content(metrics.render() + connection_metrics(),
                  "text/plain; version=0.0.4; charset=utf-8");
  });
}

// One catch-all around every handler: an API error is its problem; anything else is logged
// and answered 500 without leaking its text.
Service::Impl::Fn Service::Impl::guarded(Fn fn) {
  return [this, fn = std::move(fn)](const httplib::Request& req, httplib::Response& res) {
    ConnectionPool::handling();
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
      send_problem(
          res, ApiError(ErrorCode::kInternal, "", "internal error (request id " + t_ctx.id + ")"));
    }
  };
}

int Service::Impl::retry_after_s() const {
  const double per = std::max(gate.mean_solve_seconds(), 0.1);
  const double wait = per * (gate.queued() + 1) / cfg.solver_workers;
  return std::clamp(static_cast<int>(std::ceil(wait)), 1, 60);
}

void Service::Impl::precode(const httplib::Request& req, httplib::Response& res) {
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
  pr.options.threads = cfg.solve_threads;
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

void Service::Impl::plan(const httplib::Request& req, httplib::Response& res) {
  const api::PlanRequest pr = api::parse_plan_request(api::parse_json(req.body), limits);
  const auto reg = policies();
  api::PlanDecision decision;
  {
    const FifoGate::Slot turn(plan_gate);
    // The helper threads shorten a request that is alone; with others waiting, every core
    // already has a turn's work, and handing UAVs to a helper only adds wake-ups.
    decision =
        api::decide_plan(*reg, pr, plan_gate.waiting() == 0 ? inference_pool.get() : nullptr);
  }
  metrics.inference(decision.inference_ms / 1e3);
  send_json(res, 200, api::plan_response(pr, decision));
}

void Service::Impl::evaluate(const httplib::Request& req, httplib::Response& res) {
  const api::EvaluateRequest er = api::parse_evaluate_request(api::parse_json(req.body), limits);
  send_json(res, 200, api::evaluate_response(er));
}

void Service::Impl::scenario(const httplib::Request& req, httplib::Response& res) {
  const std::string name = req.path.substr(std::string("/v1/scenarios/").size());
  const auto set = scenario_set();
  const auto it = set->find(name);
  if (it == set->end())
    throw ApiError(ErrorCode::kUnknownScenario, "", "no scenario named '" + name + "'");
  send_json(res, 200, it->second);
}

void Service::Impl::scenario_list(httplib::Response& res) {
  json list = json::array();
  for (const auto& [name, s] : *scenario_set())
    list.push_back({{"name", name},
                    {"uavs", s.contains("uavs") ? s["uavs"].size() : 0},
                    {"gts", s.contains("gts") ? s["gts"].size() : 0},
                    {"eves", s.contains("eves") ? s["eves"].size() : 0}});
  send_json(res, 200, {{"scenarios", list}});
}

void Service::Impl::readiness(httplib::Response& res) {
  if (!metrics.ready) {
    res.set_header("Retry-After", "1");
    send_problem(res, ApiError(ErrorCode::kShuttingDown, "", "the server is draining"));
    return;
  }
  send_json(res, 200,
            {{"status", "ready"},
             {"policies", metrics.policies_loaded.load()},
             {"solver_workers", cfg.solver_workers},
             {"solves_in_flight", metrics.solves_in_flight.load()},
             {"solves_queued", metrics.solves_queued.load()}});
}

}  // namespace hetuav::server

#include "hetuav/api/client_json.hpp"

#include <map>
#include <stdexcept>

#include "hetuav/api/json_reader.hpp"

namespace hetuav::api {
namespace {

using nlohmann::json;

json xy(const Vec2& p, double z) { return json::array({p.x(), p.y(), z}); }

json problem_members(const PrecodingProblem& p) {
  const ProblemGeometry& g = p.geometry;
  if (g.empty() || static_cast<int>(g.uav_xy.size()) != p.uavs())
    throw std::invalid_argument(
        "precode_request_json: the problem has no geometry (build it with make_problem)");
  json j;
  j["antennas"] = p.antennas;
  j["noise_w"] = p.noise_w;
  j["uavs"] = json::array();
  for (int k = 0; k < p.uavs(); ++k) {
    const auto uk = static_cast<std::size_t>(k);
    j["uavs"].push_back({{"position_m", xy(g.uav_xy[uk], g.uav_altitude_m[uk])},
                         {"coverage_m", g.coverage_m[uk]},
                         {"capacity", g.capacity[uk]},
                         {"max_power_w", p.max_power_w[uk]}});
  }
  j["gts"] = json::array();
  for (const auto& q : g.gt_xy) j["gts"].push_back({{"position_m", xy(q, 0.0)}});
  j["eves"] = json::array();
  for (const auto& q : g.eve_xy) j["eves"].push_back({{"position_m", xy(q, 0.0)}});
  json gt = json::array(), eve = json::array();
  for (int k = 0; k < p.uavs(); ++k) {
    json row = json::array(), erow = json::array();
    for (const auto& h : p.channels.gt[static_cast<std::size_t>(k)]) row.push_back(vector_json(h));
    for (const auto& h : p.channels.eve[static_cast<std::size_t>(k)])
      erow.push_back(vector_json(h));
    gt.push_back(std::move(row));
    eve.push_back(std::move(erow));
  }
  j["channels"] = {{"gt", std::move(gt)}, {"eve", std::move(eve)}};
  j["assignment"] = p.served;
  return j;
}

json precoders_json(const Precoders& w) {
  json a = json::array();
  for (const auto& u : w) {
    json priv = json::array();
    for (const auto& v : u.priv) priv.push_back(vector_json(v));
    a.push_back({{"common", vector_json(u.common)}, {"private", std::move(priv)}});
  }
  return a;
}

PrecodeStatus status_of(const std::string& s) {
  if (s == "converged") return PrecodeStatus::kConverged;
  if (s == "max_iterations") return PrecodeStatus::kMaxIterations;
  if (s == "deadline") return PrecodeStatus::kDeadline;
  if (s == "no_served_gts") return PrecodeStatus::kNoServedGts;
  throw ApiError(ErrorCode::kInvalidValue, "/status", "unknown status '" + s + "'");
}

}  // namespace

json precode_request_json(const PrecodingProblem& problem, const std::string& method,
                          const MethodOptions& options, const Precoders* warm_start) {
  json j = problem_members(problem);
  json o = {{"method", method},
            {"max_iterations", options.max_iterations},
            {"tolerance", options.tolerance}};
  if (options.deadline_ms) o["deadline_ms"] = *options.deadline_ms;
  j["options"] = std::move(o);
  if (warm_start) j["warm_start"] = {{"uavs", precoders_json(*warm_start)}};
  return j;
}

json evaluate_request_json(const PrecodingProblem& problem, const Precoders& precoders) {
  json j = problem_members(problem);
  j["precoders"] = precoders_json(precoders);
  return j;
}

PrecodeReport parse_precode_response(const json& body, const PrecodingProblem& problem) {
  ObjectReader r(body, "", Nulls::kAbsent);
  PrecodeReport rep;
  rep.status = status_of(r.string("status"));
  rep.method = r.string("method");
  rep.message = r.opt_string("message").value_or("");
  const int K = problem.uavs(), M = problem.antennas;
  const json& uavs = read_array(r.required("uavs"), "/uavs", static_cast<std::size_t>(K),
                                static_cast<std::size_t>(K));
  rep.precoders.resize(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const std::string pk = child_pointer("/uavs", uk);
    ObjectReader u(uavs[uk], pk, Nulls::kAbsent);
    const json& served = read_array(u.required("served_gts"), u.at("served_gts"));
    const json& priv =
        read_array(u.required("private"), u.at("private"), served.size(), served.size());
    std::map<int, CVec> by_gt;
    for (std::size_t s = 0; s < served.size(); ++s)
      by_gt[static_cast<int>(
          read_integer(served[s], child_pointer(u.at("served_gts"), s), 0, 1 << 30))] =
          read_vector(priv[s], child_pointer(u.at("private"), s), M);
    rep.precoders[uk].common = read_vector(u.required("common"), u.at("common"), M);
    for (int i : problem.served[uk]) {
      const auto it = by_gt.find(i);
      if (it == by_gt.end())
        throw ApiError(ErrorCode::kInvalidValue, u.at("served_gts"),
                       "the response does not serve GT " + std::to_string(i) + " from UAV " +
                           std::to_string(k) + " as the request assigned");
      rep.precoders[uk].priv.push_back(it->second);
    }
  }
  ObjectReader s(r.required("solver"), "/solver", Nulls::kAbsent);
  rep.iterations = static_cast<int>(s.integer("iterations", 0, 1 << 30));
  rep.rank_one_residual = s.number("rank_one_residual");
  rep.solve_ms = s.number("solve_ms");
  for (const auto& t : read_array(s.required("trace"), s.at("trace")))
    rep.trace.push_back(read_number(t, s.at("trace")));
  rep.evaluation = evaluate(problem, rep.precoders);
  return rep;
}

json plan_request_json(const PlanRequest& req) {
  const SwarmState& st = req.state;
  json j;
  j["policy"] = req.policy;
  j["area_m"] = st.area_m;
  j["uavs"] = json::array();
  for (std::size_t k = 0; k < st.uav_positions.size(); ++k) {
    json u = {{"position_m", xy(st.uav_positions[k], req.altitude_m)},
              {"coverage_m", st.coverage_m[k]},
              {"capacity", st.capacity[k]}};
    if (k < req.previous_actions.size() && req.previous_actions[k] >= 0)
      u["previous_action"] = req.previous_actions[k];
    j["uavs"].push_back(std::move(u));
  }
  j["gts"] = json::array();
  for (const auto& g : st.gts) j["gts"].push_back({{"position_m", xy(g, 0.0)}});
  j["eves"] = json::array();
  for (const auto& e : st.eves) j["eves"].push_back({{"position_m", xy(e, 0.0)}});
  j["mode"] = req.sample ? "sample" : "greedy";
  j["seed"] = req.seed;
  j["mask"] = req.mask;
  j["collision_m"] = req.collision_m;
  return j;
}

PlanReply parse_plan_response(const json& body) {
  ObjectReader r(body, "", Nulls::kAbsent);
  PlanReply out;
  out.policy = r.string("policy");
  out.policy_sha256 = r.string("policy_sha256");
  out.inference_ms = r.number("inference_ms");
  const json& acts = read_array(r.required("actions"), "/actions");
  for (std::size_t k = 0; k < acts.size(); ++k) {
    ObjectReader a(acts[k], child_pointer("/actions", k), Nulls::kAbsent);
    PlannedAction pa;
    pa.uav = static_cast<int>(a.integer("uav", 0, 1 << 30));
    pa.action = static_cast<int>(a.integer("action", 0, 1 << 30));
    pa.speed_mps = a.number("speed_mps");
    pa.direction = a.string("direction");
    pa.masked_actions = static_cast<int>(a.integer("masked_actions", 0, 1 << 30));
    for (const auto& x : read_array(a.required("next_position_m"), a.at("next_position_m"), 3, 3))
      pa.next_position_m.push_back(read_number(x, a.at("next_position_m")));
    for (const auto& x : read_array(a.required("probabilities"), a.at("probabilities")))
      pa.probabilities.push_back(read_number(x, a.at("probabilities")));
    if (const json* pc = a.optional("precoding")) {
      ObjectReader c(*pc, a.at("precoding"), Nulls::kAbsent);
      pa.codebook_entry = static_cast<int>(c.integer("codebook_entry", 0, 1 << 30));
    }
    out.actions.push_back(std::move(pa));
  }
  return out;
}

std::vector<PolicyInfo> parse_policies_response(const json& body) {
  ObjectReader r(body, "", Nulls::kAbsent);
  std::vector<PolicyInfo> out;
  const json& list = read_array(r.required("policies"), "/policies");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = child_pointer("/policies", i);
    ObjectReader p(list[i], at, Nulls::kAbsent);
    PolicyInfo info;
    info.name = p.string("name");
    info.version = p.string("version");
    info.sha256 = p.string("sha256");
    info.scenario = p.has("scenario") ? p.string("scenario") : "";
    info.agents = static_cast<int>(p.integer("agents", 1, 64));
    for (const auto& a : read_array(p.required("uav_agent"), p.at("uav_agent")))
      info.uav_agent.push_back(static_cast<int>(read_integer(a, p.at("uav_agent"), 0, 63)));
    ObjectReader arch(p.required("architecture"), p.at("architecture"), Nulls::kAbsent);
    info.actions = static_cast<int>(arch.integer("actions", 1, 1 << 20));
    ObjectReader enc(p.required("action_encoding"), p.at("action_encoding"), Nulls::kAbsent);
    for (const auto& v : read_array(enc.required("speed_levels_mps"), enc.at("speed_levels_mps")))
      info.speed_levels_mps.push_back(read_number(v, enc.at("speed_levels_mps")));
    info.coupled = enc.has("precoding_codebook");
    out.push_back(std::move(info));
  }
  return out;
}

}  // namespace hetuav::api

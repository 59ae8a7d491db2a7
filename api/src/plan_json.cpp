#include "hetuav/api/plan_json.hpp"

#include <algorithm>
#include <chrono>
#include <utility>

#include "hetuav/api/json_reader.hpp"
#include "hetuav/model/random.hpp"
#include "hetuav/policy/actions.hpp"
#include "hetuav/policy/safe_actions.hpp"
#include "hetuav/precoding/codebook.hpp"
#include "hetuav/runtime/worker_pool.hpp"

namespace hetuav::api {
namespace {

constexpr long long kMaxPreviousAction = 1 << 20;

Vec2 read_xy(const json& j, const std::string& ptr, double area, double* z) {
  read_array(j, ptr, 3, 3);
  const double x = read_number(j[0], child_pointer(ptr, 0), {0.0, area});
  const double y = read_number(j[1], child_pointer(ptr, 1), {0.0, area});
  const double zz = read_number(j[2], child_pointer(ptr, 2), {0.0, 1e4});
  if (z) *z = zz;
  return {x, y};
}

std::vector<Vec2> read_nodes(const ObjectReader& r, std::string_view key, int max, double area) {
  std::vector<Vec2> out;
  const json* arr = r.optional(key);
  if (!arr) return out;
  read_array(*arr, r.at(key), 0, static_cast<std::size_t>(max), true);
  for (std::size_t i = 0; i < arr->size(); ++i) {
    ObjectReader n((*arr)[i], child_pointer(r.at(key), i));
    n.allow_only({"position_m"});
    out.push_back(read_xy(n.required("position_m"), n.at("position_m"), area, nullptr));
  }
  return out;
}

}  // namespace

json policies_json(const PolicyRegistry& registry) {
  json list = json::array();
  for (const auto& name : registry.names()) {
    const Policy* p = registry.find(name);
    if (!p) continue;
    json m = p->manifest;
    m["name"] = p->name;
    m["version"] = p->version;
    m["sha256"] = p->sha256;
    m["scenario"] = p->scenario;
    m["agents"] = static_cast<int>(p->agents.size());
    m["uav_agent"] = p->uav_agent;
    list.push_back(std::move(m));
  }
  return {{"policies", std::move(list)}};
}

PlanRequest parse_plan_request(const json& j, const RequestLimits& L) {
  ObjectReader r(j, "");
  r.allow_only({"policy", "area_m", "uavs", "gts", "eves", "mode", "seed", "mask", "collision_m"});
  PlanRequest req;
  req.policy = r.string("policy");
  req.state.area_m = r.number("area_m", {0.0, L.max_coordinate_m, true, false});
  const double D = req.state.area_m;
  const json& uavs =
      read_array(r.required("uavs"), r.at("uavs"), 1, static_cast<std::size_t>(L.max_uavs), true);
  for (std::size_t k = 0; k < uavs.size(); ++k) {
    ObjectReader u(uavs[k], child_pointer(r.at("uavs"), k));
    u.allow_only({"position_m", "coverage_m", "capacity", "previous_action"});
    double z = 0.0;
    req.state.uav_positions.push_back(read_xy(u.required("position_m"), u.at("position_m"), D, &z));
    if (k == 0) req.altitude_m = z;
    req.state.coverage_m.push_back(u.number("coverage_m", {0.0, 2 * L.max_coordinate_m}));
    req.state.capacity.push_back(static_cast<int>(u.integer("capacity", 0, L.max_gts)));
    // Its range is the policy's action encoding, checked by plan().
    if (const auto prev = u.opt_integer("previous_action", 0, kMaxPreviousAction)) {
      req.previous_actions.resize(uavs.size(), -1);
      req.previous_actions[k] = static_cast<int>(*prev);
    }
  }
  req.state.gts = read_nodes(r, "gts", L.max_gts, D);
  req.state.eves = read_nodes(r, "eves", L.max_eves, D);
  const std::string mode = r.opt_string("mode").value_or("greedy");
  if (mode != "greedy" && mode != "sample")
    throw ApiError(ErrorCode::kInvalidValue, "/mode",
                   "mode must be 'greedy' or 'sample', got '" + mode + "'");
  req.sample = mode == "sample";
  req.seed = static_cast<std::uint64_t>(r.opt_integer("seed", 0, (1LL << 53)).value_or(0));
  req.mask = r.opt_boolean("mask").value_or(true);
  req.collision_m = r.number_or("collision_m", req.collision_m, {0.0, L.max_coordinate_m});
  return req;
}

namespace {

// The action of one UAV: the most probable (greedy) or a seeded draw, among the actions whose
// movement `allowed` admits (all when null; a coupled policy's head holds per_move actions per
// movement).
int choose_action(const VecF& probs, const char* allowed, int per_move, bool sample, Rng rng) {
  auto ok = [&](int i) { return !allowed || allowed[i / per_move]; };
  int a = -1;
  if (sample) {
    // Unmasked, the draw is against the distribution as the actor gave it (total 1).
    double total = allowed ? 0.0 : 1.0;
    for (int i = 0; allowed && i < probs.size(); ++i)
      if (ok(i)) total += probs[i];
    const double u = rng.uniform() * total;
    double acc = 0.0;
    for (int i = 0; i < probs.size(); ++i) {
      if (!ok(i)) continue;
      a = i;  // the last admissible one when rounding leaves u at the total
      acc += probs[i];
      if (u < acc) break;
    }
    return a;
  }
  for (int i = 0; i < probs.size(); ++i)
    if (ok(i) && (a < 0 || probs[i] > probs[a])) a = i;
  return a;
}

// The request's state with each UAV's previous move as a velocity of the policy's action
// encoding (a move outside it is an error at /uavs/k/previous_action, whatever the layout).
// The request's own state when there are none or the policy's layout does not read them;
// otherwise a per-thread copy whose storage is reused.
const SwarmState& with_previous_velocities(const PlanRequest& req, const Policy& p) {
  // A request built in code (not parsed) may hold any count: one per UAV or none.
  if (!req.previous_actions.empty() &&
      req.previous_actions.size() != req.state.uav_positions.size())
    throw ApiError(ErrorCode::kInvalidValue, "/uavs",
                   "previous_actions has " + std::to_string(req.previous_actions.size()) +
                       " entries for " + std::to_string(req.state.uav_positions.size()) + " UAVs");
  const int moves = static_cast<int>(p.speed_levels_mps.size()) * kDirections;
  for (std::size_t k = 0; k < req.previous_actions.size(); ++k)
    if (req.previous_actions[k] >= moves)
      throw ApiError(ErrorCode::kInvalidValue, "/uavs/" + std::to_string(k) + "/previous_action",
                     "previous_action " + std::to_string(req.previous_actions[k]) +
                         " is not a move of policy '" + p.name + "' (0.." +
                         std::to_string(moves - 1) + ")");
  if (req.previous_actions.empty() || p.layout.version == TokenVersion::kV1) return req.state;
  thread_local SwarmState st;
  st = req.state;
  st.previous_velocity_mps.assign(req.state.uav_positions.size(), Vec2::Zero());
  for (std::size_t k = 0; k < req.previous_actions.size(); ++k) {
    const int m = req.previous_actions[k];
    if (m >= 0) st.previous_velocity_mps[k] = move_velocity(p.speed_levels_mps, m);
  }
  return st;
}

}  // namespace

PlanDecision decide_plan(const PolicyRegistry& registry, const PlanRequest& req, WorkerPool* pool) {
  const Policy* p = registry.find(req.policy);
  if (!p)
    throw ApiError(ErrorCode::kUnknownPolicy, "/policy", "no policy named '" + req.policy + "'");
  const int K = static_cast<int>(req.state.uav_positions.size());
  std::vector<int> agent(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    try {
      agent[static_cast<std::size_t>(k)] = p->agent_for(k, K);
    } catch (const std::invalid_argument& e) {
      throw ApiError(ErrorCode::kInvalidValue, "/uavs", e.what());
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const SwarmState& state = with_previous_velocities(req, *p);
  std::vector<std::shared_ptr<const ActorWeights>> actors;
  actors.reserve(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k)
    actors.push_back(p->agents[static_cast<std::size_t>(agent[static_cast<std::size_t>(k)])]);
  // Per-thread probabilities whose entries keep their storage: no allocation for the networks
  // once warm.
  thread_local std::vector<VecF> swarm_probs;
  swarm_probabilities(state, actors, swarm_probs, p->layout, pool);
  // Coupled policies: action a = movement * codebook + entry.
  const int per_move = std::max(p->codebook, 1);
  const SafeActions safe(req.state.area_m, req.collision_m, p->speed_levels_mps);
  // UAVs decide in index order: the decided ones at their next positions (the safe-action rule).
  std::vector<Vec2> next = req.state.uav_positions;
  std::vector<char> mask;
  PlanDecision out;
  out.policy = p;
  out.uavs.resize(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const VecF& probs = swarm_probs[static_cast<std::size_t>(k)];
    PlanDecision::Uav& u = out.uavs[static_cast<std::size_t>(k)];
    const char* allowed = nullptr;
    if (req.mask) {
      u.masked_actions = safe.choices(next, static_cast<std::size_t>(k), mask);
      allowed = mask.data();
    }
    const int a = choose_action(probs, allowed, per_move, req.sample,
                                Rng::keyed({req.seed, static_cast<std::uint64_t>(k)}));
    u.move = a / per_move;
    if (p->codebook) u.codebook_entry = a % per_move;
    const Vec2 t = safe.target(next[static_cast<std::size_t>(k)], u.move);
    const double D = req.state.area_m;
    next[static_cast<std::size_t>(k)] = {std::clamp(t.x(), 0.0, D), std::clamp(t.y(), 0.0, D)};
    u.next = next[static_cast<std::size_t>(k)];
    u.probabilities.assign(probs.data(), probs.data() + probs.size());
  }
  out.inference_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

json plan_response(const PlanRequest& req, const PlanDecision& d) {
  const Policy& p = *d.policy;
  json actions = json::array();
  for (std::size_t k = 0; k < d.uavs.size(); ++k) {
    const PlanDecision::Uav& u = d.uavs[k];
    const auto dir = static_cast<Direction>(u.move % kDirections);
    json ja;
    ja["uav"] = k;
    ja["action"] = u.move;
    ja["speed_mps"] = move_speed(p.speed_levels_mps, u.move);
    ja["direction"] = std::string(direction_name(dir));
    ja["next_position_m"] = {u.next.x(), u.next.y(), req.altitude_m};
    ja["probabilities"] = u.probabilities;
    ja["masked_actions"] = u.masked_actions;
    if (u.codebook_entry >= 0)
      ja["precoding"] = {{"codebook_entry", u.codebook_entry},
                         {"name", codebook_entry_name(u.codebook_entry)}};
    actions.push_back(std::move(ja));
  }
  return {{"policy", p.name},
          {"policy_sha256", p.sha256},
          {"actions", actions},
          {"inference_ms", d.inference_ms}};
}

json plan(const PolicyRegistry& registry, const PlanRequest& req, WorkerPool* pool) {
  return plan_response(req, decide_plan(registry, req, pool));
}

}  // namespace hetuav::api

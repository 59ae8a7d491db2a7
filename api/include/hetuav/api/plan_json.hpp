// POST /v1/plan: JSON mapping and the swarm planner over a loaded policy.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "hetuav/api/policy_file.hpp"
#include "hetuav/api/precode_json.hpp"
#include "hetuav/policy/observation.hpp"

namespace hetuav {
class WorkerPool;
}

namespace hetuav::api {

struct PlanRequest {
  std::string policy;
  SwarmState state;
  double altitude_m = 100.0;  ///< the UAVs' z (echoed in next_position_m)
  bool sample = false;        ///< mode: greedy (false) or seeded sampling
  std::uint64_t seed = 0;
  /// Safe actions (policy/safe_actions.hpp): each UAV picks among its admissible moves only.
  bool mask = true;
  /// d_c of the safe-action rule (request member collision_m; default the model's).
  double collision_m = ModelParams{}.collision_m;
  /// Per UAV, the move index it made in the previous slot (the last response's `action`), -1
  /// when not given (it hovered or just started); empty: none given. v2 tokens read it as the
  /// UAV's previous velocity; v1 policies ignore it.
  std::vector<int> previous_actions;
};

/// Parses and validates a /v1/plan request (ApiError with the JSON pointer on failure).
PlanRequest parse_plan_request(const nlohmann::json& j, const RequestLimits& limits = {});

/// What a policy decided for a swarm: each UAV's move, in index order.
struct PlanDecision {
  struct Uav {
    int move = 0;
    int codebook_entry = -1;  ///< coupled policies: the precoding entry chosen with the move
    Vec2 next;                ///< the position the move leads to (clipped to the area)
    std::vector<float> probabilities;
    int masked_actions = 0;
  };
  const Policy* policy = nullptr;
  std::vector<Uav> uavs;
  double inference_ms = 0.0;  ///< the actors and the choices
};

/// Runs every UAV's actor (one call for the swarm, spread over `pool` when given; see
/// swarm_probabilities) and chooses each UAV's action among the safe ones.
/// Throws ApiError(kUnknownPolicy) or ApiError(kInvalidValue) for a UAV-count mismatch.
PlanDecision decide_plan(const PolicyRegistry& registry, const PlanRequest& request,
                         WorkerPool* pool = nullptr);
/// The /v1/plan response of a decision.
nlohmann::json plan_response(const PlanRequest& request, const PlanDecision& decision);
/// decide_plan, then plan_response.
nlohmann::json plan(const PolicyRegistry& registry, const PlanRequest& request,
                    WorkerPool* pool = nullptr);

/// GET /v1/policies: every loaded policy's manifest (name, version, sha256, architecture, action
/// encoding, observation layout, agents and uav_agent, scenario, recipe; no test vectors).
nlohmann::json policies_json(const PolicyRegistry& registry);

}  // namespace hetuav::api

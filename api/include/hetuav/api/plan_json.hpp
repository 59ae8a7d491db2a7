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

/// Runs every UAV's actor (one call for the swarm, spread over `pool` when given; see
/// swarm_probabilities) and returns the /v1/plan response.
/// Throws ApiError(kUnknownPolicy) or ApiError(kInvalidValue) for a UAV-count mismatch.
nlohmann::json plan(const PolicyRegistry& registry, const PlanRequest& request,
                    WorkerPool* pool = nullptr);

/// GET /v1/policies: every loaded policy's manifest (name, version, sha256, architecture, action
/// encoding, observation layout, agents and uav_agent, scenario, recipe; no test vectors).
nlohmann::json policies_json(const PolicyRegistry& registry);

}  // namespace hetuav::api

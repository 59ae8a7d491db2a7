// The client side of the wire mapping: core types -> request bodies, response bodies -> core
// types. Used by the client library; the service side lives in precode_json.hpp/plan_json.hpp.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/precode_json.hpp"

namespace hetuav::api {

/// A /v1/precode request that restates `problem` exactly: its geometry (positions, radii,
/// capacities), channels, noise in watts, per-UAV budgets and assignment. Throws
/// std::invalid_argument when the problem has no geometry (see ProblemGeometry).
nlohmann::json precode_request_json(const PrecodingProblem& problem, const std::string& method,
                                    const MethodOptions& options, const Precoders* warm_start);

/// A /v1/evaluate request for `precoders` on `problem`.
nlohmann::json evaluate_request_json(const PrecodingProblem& problem, const Precoders& precoders);

/// The report of a /v1/precode response, precoders in `problem`'s served order; the evaluation
/// is recomputed with the core evaluator (the same code the server ran). Throws ApiError
/// (kInvalidValue / kInvalidDimension...) when the body does not fit the problem.
PrecodeReport parse_precode_response(const nlohmann::json& body, const PrecodingProblem& problem);

/// One UAV's decision from /v1/plan.
struct PlannedAction {
  int uav = 0;
  int action = 0;
  double speed_mps = 0.0;
  std::string direction;
  std::vector<double> next_position_m;
  std::vector<double> probabilities;
  int codebook_entry = -1;  ///< a coupled policy's precoding choice (precoding.codebook_entry)
  int masked_actions = 0;   ///< movements the safe-action rule excluded
};
struct PlanReply {
  std::string policy, policy_sha256;
  std::vector<PlannedAction> actions;
  double inference_ms = 0.0;
};

/// A policy as GET /v1/policies lists it.
struct PolicyInfo {
  std::string name, version, sha256, scenario;
  int agents = 0;              ///< actor networks
  std::vector<int> uav_agent;  ///< each UAV's actor
  int actions = 0;             ///< the action head's size
  std::vector<double> speed_levels_mps;
  bool coupled = false;  ///< an action also picks a precoding codebook entry
};
/// Parses a /v1/policies response (ApiError on a malformed body).
std::vector<PolicyInfo> parse_policies_response(const nlohmann::json& body);

/// A /v1/plan request for a swarm state.
nlohmann::json plan_request_json(const PlanRequest& request);
/// Parses a /v1/plan response (ApiError on a malformed body).
PlanReply parse_plan_response(const nlohmann::json& body);

}  // namespace hetuav::api

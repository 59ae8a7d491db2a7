// JSON mapping of POST /v1/precode and POST /v1/evaluate (docs/api.md), shared by
// the offline CLI, the service and the client.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "hetuav/api/errors.hpp"
#include "hetuav/model/rates.hpp"
#include "hetuav/precoding/baselines.hpp"

namespace hetuav::api {

/// Bounds every request is checked against.
struct RequestLimits {
  int max_uavs = 64;
  int max_gts = 2048;
  int max_eves = 256;
  int max_antennas = 64;
  double max_coordinate_m = 1e5;  ///< |x|, |y| of any position
  double max_altitude_m = 1e4;    ///< z of any position
  double max_power_w = 1e4;       ///< per-UAV budget
  double max_channel_abs = 1e6;   ///< |re|, |im| of any channel entry
  int max_iterations = 1000;
  double max_deadline_ms = 1e6;
  /// Methods s2dc and direct: the largest convex_step_size (core/rates.hpp) of a problem, with
  /// M = 2 and with any other M (the Cholesky form's steps are far denser). Measured on 2 cores
  /// (README, "Request limits"): at these sizes one convex step takes about a second and a few
  /// hundred MB; the largest requests the other bounds allow took minutes and GBs.
  double max_convex_step_m2 = 2e7;
  double max_convex_step = 1e6;
};

struct PrecodeRequest {
  PrecodingProblem problem;
  std::string method = "s2dc";
  MethodOptions options;
  std::optional<Precoders> warm_start;
  bool channels_given = false;  ///< false: generated from positions and channel_seed
};

/// Parses and validates a /v1/precode request. Throws ApiError with the JSON pointer of the
/// first bad field.
PrecodeRequest parse_precode_request(const nlohmann::json& j, const RequestLimits& limits = {});

/// The 200 response of /v1/precode.
nlohmann::json precode_response(const PrecodeRequest& request, const PrecodeReport& report);

/// Parses the `uavs` precoder list of a response/evaluate body (shapes checked against the
/// problem); `pointer` is where the list sits.
Precoders parse_precoders(const nlohmann::json& j, const std::string& pointer,
                          const PrecodingProblem& problem, const RequestLimits& limits);

/// POST /v1/evaluate: the problem members of a precode request plus caller-given precoders
/// (`precoders`: the shapes of the precode response's `uavs`).
struct EvaluateRequest {
  PrecodingProblem problem;
  Precoders precoders;
  bool channels_given = false;
};
EvaluateRequest parse_evaluate_request(const nlohmann::json& j, const RequestLimits& limits = {});
/// Rates, F, power use and constraint checks of the given precoders.
nlohmann::json evaluate_response(const EvaluateRequest& request);

/// A complex vector as a list of [re, im] pairs, and back: exactly M entries, each bounded by
/// limits.max_channel_abs (ApiError with the pointer of the bad entry).
nlohmann::json vector_json(const CVec& v);
CVec read_vector(const nlohmann::json& j, const std::string& pointer, int M,
                 const RequestLimits& limits = {});

/// An RFC 9457 problem body for an error.
nlohmann::json problem_json(const ApiError& e);

}  // namespace hetuav::api

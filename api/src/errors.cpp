#include "hetuav/api/errors.hpp"

#include <string>

namespace hetuav::api {

const ErrorInfo& error_info(ErrorCode c) {
  static const ErrorInfo table[] = {
      {400, "invalid_json", "Request body is not valid JSON"},
      {400, "invalid_type", "A field has the wrong type"},
      {400, "missing_field", "A required field is missing"},
      {400, "unknown_field", "Unknown field"},
      {400, "out_of_range", "A value is out of range"},
      {400, "invalid_dimension", "An array has the wrong length"},
      {400, "too_many", "Too many entities"},
      {400, "invalid_assignment", "The assignment is not legal"},
      {400, "invalid_value", "A value is not allowed"},
      {404, "unknown_scenario", "Unknown scenario"},
      {404, "unknown_policy", "Unknown policy"},
      {500, "internal", "Internal error"},
      {404, "not_found", "No such route"},
      {405, "method_not_allowed", "Method not allowed on this route"},
      {411, "length_required", "A body needs a Content-Length"},
      {413, "payload_too_large", "Request body too large"},
      {415, "unsupported_media_type", "Unsupported media type or encoding"},
      {503, "solver_saturated", "Every solver worker is busy"},
      {503, "shutting_down", "The server is shutting down"},
      {400, "bad_request", "Malformed HTTP request"},
      {401, "unauthorized", "A valid API key is required"},
      {408, "request_timeout", "The request did not arrive in time"},
      {503, "too_many_connections", "The server's connection limit is reached"},
  };
  static_assert(sizeof table / sizeof table[0] ==
                static_cast<int>(ErrorCode::kTooManyConnections) + 1);
  return table[static_cast<int>(c)];
}

std::string error_type_uri(ErrorCode c) {
  std::string code(error_info(c).code);
  for (char& ch : code)
    if (ch == '_') ch = '-';
  return std::string(kErrorTypeBase) + code;
}

}  // namespace hetuav::api

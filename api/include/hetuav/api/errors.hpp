// The error catalogue: every error the API reports, with its HTTP status, a stable machine
// code and the JSON pointer of the offending field (RFC 9457 problem details).
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace hetuav::api {

enum class ErrorCode {
  kInvalidJson,        ///< 400 body is not JSON
  kInvalidType,        ///< 400 a field has the wrong JSON type
  kMissingField,       ///< 400 a required field is absent
  kUnknownField,       ///< 400 a key the schema does not know (typos would change meaning)
  kOutOfRange,         ///< 400 a number outside its allowed range (or not finite)
  kInvalidDimension,   ///< 400 an array with the wrong length
  kTooMany,            ///< 400 an entity count over the service bounds
  kInvalidAssignment,  ///< 400 assignment breaks capacity, coverage or one-UAV-per-GT
  kInvalidValue,       ///< 400 a string outside its enumeration, or an inconsistent combination
  kUnknownScenario,    ///< 404 no scenario of that name
  kUnknownPolicy,      ///< 404 no policy of that name
  kInternal,           ///< 500 a bug: never expected
  // Transport-level errors of the service (never raised by the request parsers).
  kNotFound,              ///< 404 no such route
  kMethodNotAllowed,      ///< 405 the route exists, the method does not
  kLengthRequired,        ///< 411 a body without Content-Length (or chunked)
  kPayloadTooLarge,       ///< 413 Content-Length over the server's body limit
  kUnsupportedMediaType,  ///< 415 not application/json, or a Content-Encoding
  kSaturated,             ///< 503 every solver worker busy and the queue full (Retry-After)
  kShuttingDown,          ///< 503 the server is draining (Retry-After)
  kBadRequest,            ///< 400 an HTTP-level malformed request (request line, headers)
  kUnauthorized,          ///< 401 a data route without a valid API key (WWW-Authenticate)
  kRequestTimeout,        ///< 408 the request's headers did not arrive in time (then closed)
  kTooManyConnections,    ///< 503 the connection limit is reached (the connection is closed)
};

struct ErrorInfo {
  int status;
  std::string_view code;   ///< e.g. "invalid_dimension"
  std::string_view title;  ///< short human summary
};
const ErrorInfo& error_info(ErrorCode c);

/// The base URI of the `type` member: type = kErrorTypeBase + code with '_' -> '-'.
inline constexpr std::string_view kErrorTypeBase = "https://hetuav.dev/errors/";
std::string error_type_uri(ErrorCode c);

/// An API error: what went wrong (detail) and where (JSON pointer, "" for the whole document).
class ApiError : public std::runtime_error {
 public:
  ApiError(ErrorCode code, std::string pointer, const std::string& detail)
      : std::runtime_error(detail), code_(code), pointer_(std::move(pointer)), detail_(detail) {}
  ErrorCode code() const { return code_; }
  const std::string& pointer() const { return pointer_; }
  /// The whole detail (what() is a C string: it ends at a NUL a request's key or value holds).
  const std::string& detail() const { return detail_; }
  int status() const { return error_info(code_).status; }

 private:
  ErrorCode code_;
  std::string pointer_;
  std::string detail_;
};

}  // namespace hetuav::api

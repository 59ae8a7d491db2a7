// The service's HTTP primitives over cpp-httplib: the request's context, request ids, JSON and
// problem responses, the media-type check and the route table. Private to server/.
#pragma once

#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

#include "hetuav/api/errors.hpp"
// Before httplib (below): this pulls in Eigen.
#include "hetuav/api/precode_json.hpp"

// Last: <resolv.h>, which httplib pulls in, defines the macro _res that Eigen uses as a name.
#include <httplib.h>

namespace hetuav::server::http {

using Clock = std::chrono::steady_clock;

// What one request carries from pre-routing to the logger. httplib runs a request's handlers
// on one thread, so a thread-local is the request's context.
struct RequestContext {
  Clock::time_point start;
  std::string route = "other";
  std::string id;
  bool counted = false;
};
extern thread_local RequestContext t_ctx;

double seconds_since(Clock::time_point t);

/// A caller's X-Request-Id when it is 1-128 characters of [A-Za-z0-9._:-]; otherwise a fresh
/// 16-hex-digit id.
std::string request_id(const httplib::Request& req);

/// A JSON response body: compact, ending with a newline (a shell prompt after curl then starts
/// its own line, and line-oriented tools see one complete line).
std::string body_text(const nlohmann::json& j);
void send_json(httplib::Response& res, int status, const nlohmann::json& body);
void send_problem(httplib::Response& res, const api::ApiError& e);
/// Answers with a problem and closes the connection after the response: the request's body
/// was not read, so the connection cannot carry another request.
void send_problem_and_close(httplib::Response& res, const api::ApiError& e);
/// The same for any JSON body and status.
void send_and_close(httplib::Response& res, int status, const nlohmann::json& body,
                    const char* content_type);

std::string lower(std::string s);
std::string trim(const std::string& s);
/// application/json or application/<x>+json, with at most a utf-8 charset parameter.
bool is_json_media_type(const std::string& value);

struct RouteSpec {
  const char* path;     // the template (/v1/scenarios/{name})
  const char* methods;  // the Allow header
  bool post;
  bool health;  // /livez, /readyz, /metrics: open without a key, served on the health reserve
};
/// The route a path belongs to (/v1/scenarios/{name} matched by prefix), or nullptr.
const RouteSpec* find_route(const std::string& path);

}  // namespace hetuav::server::http

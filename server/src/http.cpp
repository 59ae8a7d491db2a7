#include "http.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <random>

#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/precode_json.hpp"  // problem_json

namespace hetuav::server::http {

using api::ApiError;
using nlohmann::json;

thread_local RequestContext t_ctx;

std::string body_text(const json& j) { return api::json_text(j) + '\n'; }

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// A caller's X-Request-Id is echoed when it is 1-128 characters of [A-Za-z0-9._:-]; otherwise
// a fresh 16-hex-digit id is generated.
std::string request_id(const httplib::Request& req) {
  const std::string given = req.get_header_value("X-Request-Id");
  const bool ok = !given.empty() && given.size() <= 128 &&
                  std::all_of(given.begin(), given.end(), [](unsigned char c) {
                    return std::isalnum(c) || c == '.' || c == '_' || c == ':' || c == '-';
                  });
  if (ok) return given;
  thread_local std::mt19937_64 rng{std::random_device{}()};
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(rng()));
  return buf;
}

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body_text(body), "application/json");
}

void send_problem(httplib::Response& res, const ApiError& e) {
  res.status = e.status();
  res.set_content(body_text(api::problem_json(e)), "application/problem+json");
}

// Answers with a problem and closes the connection after the response: the request's body
// was not read, so the connection cannot carry another request. (httplib closes a connection
// whose content provider reports failure once the whole body has been written.)
void send_problem_and_close(httplib::Response& res, const ApiError& e) {
  send_and_close(res, e.status(), api::problem_json(e), "application/problem+json");
}

void send_and_close(httplib::Response& res, int status, const json& body, const char* type) {
  res.status = status;
  res.set_header("Connection", "close");
  auto text = std::make_shared<std::string>(body_text(body));
  res.set_content_provider(text->size(), type,
                           [text](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             sink.write(text->data() + offset, length);
                             return false;  // written in full; now end the connection
                           });
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

// application/json or application/<x>+json, with at most a utf-8 charset parameter.
bool is_json_media_type(const std::string& value) {
  const std::string v = lower(value);
  const auto semi = v.find(';');
  const std::string type = trim(v.substr(0, semi));
  const bool json_type =
      type == "application/json" || (type.rfind("application/", 0) == 0 && type.size() > 17 &&
                                     type.compare(type.size() - 5, 5, "+json") == 0);
  if (!json_type) return false;
  if (semi == std::string::npos) return true;
  std::string params = v.substr(semi + 1);
  std::size_t pos = 0;
  while (pos <= params.size()) {
    const auto next = params.find(';', pos);
    const std::string p = trim(params.substr(pos, next - pos));
    if (!p.empty()) {
      const auto eq = p.find('=');
      if (eq == std::string::npos) return false;
      const std::string key = trim(p.substr(0, eq));
      std::string val = trim(p.substr(eq + 1));
      if (val.size() >= 2 && val.front() == '"' && val.back() == '"')
        val = val.substr(1, val.size() - 2);
      if (key != "charset" || (val != "utf-8" && val != "utf8")) return false;
    }
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  return true;
}

namespace {
// The routes (templates; /v1/scenarios/{name} matched by prefix).
constexpr RouteSpec kRoutes[] = {
    {"/v1/precode", "POST", true, false},
    {"/v1/plan", "POST", true, false},
    {"/v1/evaluate", "POST", true, false},
    {"/v1/policies", "GET, HEAD", false, false},
    {"/v1/scenarios", "GET, HEAD", false, false},
    {"/v1/scenarios/{name}", "GET, HEAD", false, false},
    {"/livez", "GET, HEAD", false, true},
    {"/readyz", "GET, HEAD", false, true},
    {"/metrics", "GET, HEAD", false, true},
};
}  // namespace

const RouteSpec* find_route(const std::string& path) {
  for (const auto& r : kRoutes)
    if (path == r.path) return &r;
  const std::string prefix = "/v1/scenarios/";
  if (path.size() > prefix.size() && path.compare(0, prefix.size(), prefix) == 0 &&
      path.find('/', prefix.size()) == std::string::npos)
    return &kRoutes[5];
  return nullptr;
}

}  // namespace hetuav::server::http

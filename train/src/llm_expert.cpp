#include "hetuav/train/llm_expert.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "hetuav/api/policy_file.hpp"  // sha256_hex
#include "hetuav/model/energy.hpp"
// httplib.h last (its resolv.h defines macros that break Eigen).
#include <httplib.h>

namespace hetuav::train {

using nlohmann::json;

void LlmOptions::validate() const {
  if (base_url.rfind("http://", 0) != 0 && base_url.rfind("https://", 0) != 0)
    throw std::invalid_argument("llm.base_url must start with http:// or https://");
  if (model.empty()) throw std::invalid_argument("llm.model is empty");
  if (!(temperature >= 0.0 && temperature <= 2.0))
    throw std::invalid_argument("llm.temperature must be in [0, 2]");
  if (!(top_p > 0.0 && top_p <= 1.0)) throw std::invalid_argument("llm.top_p must be in (0, 1]");
  if (max_tokens < 1) throw std::invalid_argument("llm.max_tokens must be >= 1");
  if (!(timeout_s > 0.0)) throw std::invalid_argument("llm.timeout_s must be > 0");
  if (backoff_ms < 0) throw std::invalid_argument("llm.backoff_ms must be >= 0");
  if (http_retries < 0 || parse_retries < 0)
    throw std::invalid_argument("llm.http_retries and llm.parse_retries must be >= 0");
  if (cache_only && cache_dir.empty())
    throw std::invalid_argument("llm.cache_only needs llm.cache_dir");
}

std::string build_prompt(const Scenario& sc, const std::vector<Vec2>& positions, int slot) {
  const auto& P = sc.params;
  const ActionSpace space(P);
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  o << "You control a swarm of " << sc.uavs.size()
    << " heterogeneous rotary-wing UAVs that serve ground terminals (GTs) with rate-splitting "
       "multiple access while eavesdroppers (Eves) listen.\n\n"
    << "## Objective\nMaximise, over the episode, the sum of the served GTs' secrecy rates "
       "(weight "
    << sc.w_sr() << " per bit/s/Hz) minus the propulsion energy (weight " << sc.w_ec()
    << " per joule); leaving the area and collisions cost " << P.p_loc << " and " << P.p_col
    << " per UAV and slot. The precoders are computed for you each slot (S2DC): your decision is "
       "only where the UAVs fly.\n\n"
    << "## Scenario\nArea [0, " << P.area_m << "] x [0, " << P.area_m << "] m, altitude "
    << P.altitude_m << " m, " << P.antennas << " antennas per UAV, slot " << P.slot_s
    << " s, episode " << P.slots << " slots.\n";
  for (std::size_t k = 0; k < sc.uavs.size(); ++k)
    o << "UAV " << k << ": coverage radius " << sc.uavs[k].coverage_m << " m, serves at most "
      << sc.uavs[k].capacity << " GTs, power budget " << sc.uav_max_power(k) << " W.\n";
  o << "GTs (x, y in m):";
  for (std::size_t i = 0; i < sc.gts.size(); ++i)
    o << (i ? "; " : " ") << i << " (" << sc.gts[i].position.x() << ", " << sc.gts[i].position.y()
      << ")";
  o << "\nEves (x, y in m):";
  for (std::size_t e = 0; e < sc.eves.size(); ++e)
    o << (e ? "; " : " ") << e << " (" << sc.eves[e].position.x() << ", " << sc.eves[e].position.y()
      << ")";
  o << "\n\n## Channel and service model\nAir-to-ground channels with a LoS probability that grows "
       "with the elevation angle (S-curve a = "
    << P.channel.los_a << ", b = " << P.channel.los_b << "), carrier " << P.channel.carrier_hz / 1e9
    << " GHz. A UAV can serve a GT only inside its coverage radius (horizontal distance), at most "
       "its capacity, each GT by one UAV; an Eve inside a UAV's coverage overhears it and lowers "
       "the secrecy rate of the GTs that UAV serves.\n\n"
    << "## Energy\nRotary-wing propulsion power P(v): ";
  for (int l = 0; l < static_cast<int>(space.speed_levels().size()); ++l)
    o << (l ? ", " : "") << "P(" << space.speed_levels()[static_cast<std::size_t>(l)] << " m/s) = "
      << propulsion_power(P.propulsion, space.speed_levels()[static_cast<std::size_t>(l)]) << " W";
  o << ". Hovering is not the cheapest.\n\n"
    << "## Rules\nEach slot every UAV picks one action: a speed level and a direction. A move "
       "leaving the area is clipped to the border (penalty); a move bringing two UAVs closer than "
    << P.collision_m << " m is cancelled for both (penalty).\n\n"
    << "## Action encoding\nindex = speed_level * 5 + direction. Speed levels (m/s):";
  for (std::size_t l = 0; l < space.speed_levels().size(); ++l)
    o << " " << l << " = " << space.speed_levels()[l];
  o << ". Directions: 0 = +y, 1 = -y, 2 = -x, 3 = +x, 4 = still. Indices 0.." << space.size() - 1
    << "; speed level 0 or direction still means hover.\n\n"
    << "## Current state\nSlot " << slot << " of " << P.slots << ". UAV positions (x, y in m):";
  for (std::size_t k = 0; k < positions.size(); ++k)
    o << (k ? "; " : " ") << k << " (" << positions[k].x() << ", " << positions[k].y() << ")";
  o << "\n\n## Answer\nThink step by step about which GTs each UAV should serve given its "
       "coverage and capacity, which Eves to stay away from, and energy. End your answer with "
       "exactly one line:\nACTIONS: [a_0, a_1, ..., a_"
    << positions.size() - 1 << "]\nwith one action index per UAV in UAV order.\n";
  return o.str();
}

ParsedActions parse_llm_actions(const std::string& answer, int uavs, const ActionSpace& space) {
  ParsedActions out;
  static const std::regex list_re(R"(ACTIONS\s*[:=]\s*\[([^\]]*)\])", std::regex::icase);
  std::string last;
  bool listed = false;
  for (auto it = std::sregex_iterator(answer.begin(), answer.end(), list_re);
       it != std::sregex_iterator(); ++it) {
    last = (*it)[1].str();
    listed = true;
  }
  if (listed) {
    static const std::regex num_re(R"(-?\d+)");
    std::vector<long> values;
    for (auto it = std::sregex_iterator(last.begin(), last.end(), num_re);
         it != std::sregex_iterator(); ++it)
      values.push_back(std::stol((*it).str()));
    // Anything but integers, commas and blanks in the list is an error (e.g. "12.5", "x").
    static const std::regex clean_re(R"(^[\s,\d-]*$)");
    if (!std::regex_match(last, clean_re)) {
      out.error = "the ACTIONS list holds something other than integers: [" + last + "]";
      return out;
    }
    if (static_cast<int>(values.size()) != uavs) {
      out.error = "expected " + std::to_string(uavs) + " actions in the ACTIONS line, got " +
                  std::to_string(values.size());
      return out;
    }
    for (const long v : values) {
      if (v < 0 || v >= space.size()) {
        out.error =
            "action " + std::to_string(v) + " outside 0.." + std::to_string(space.size() - 1);
        out.actions.clear();
        return out;
      }
      out.actions.push_back(static_cast<int>(v));
    }
    return out;
  }
  static const std::regex uav_re(
      R"(UAV\s*(\d+)\s*[:\-]\s*speed[_ ]level\s*[=:]?\s*(\d+)\s*,?\s*direction\s*[=:]?\s*(\+x|-x|\+y|-y|still))",
      std::regex::icase);
  std::vector<int> by_uav(static_cast<std::size_t>(uavs), -1);
  int found = 0;
  for (auto it = std::sregex_iterator(answer.begin(), answer.end(), uav_re);
       it != std::sregex_iterator(); ++it) {
    const long k = std::stol((*it)[1].str());
    const long level = std::stol((*it)[2].str());
    std::string d = (*it)[3].str();
    for (auto& ch : d) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (k < 0 || k >= uavs) {
      out.error = "UAV " + std::to_string(k) + " does not exist";
      return out;
    }
    if (level < 0 || level >= static_cast<long>(space.speed_levels().size())) {
      out.error =
          "UAV " + std::to_string(k) + ": speed level " + std::to_string(level) + " does not exist";
      return out;
    }
    const Direction dir = d == "+y"   ? Direction::kPlusY
                          : d == "-y" ? Direction::kMinusY
                          : d == "-x" ? Direction::kMinusX
                          : d == "+x" ? Direction::kPlusX
                                      : Direction::kStill;
    if (by_uav[static_cast<std::size_t>(k)] < 0) ++found;
    by_uav[static_cast<std::size_t>(k)] = space.encode(static_cast<int>(level), dir);
  }
  if (found == 0) {
    out.error = "no 'ACTIONS: [...]' line and no 'UAV k: speed_level L, direction D' lines";
    return out;
  }
  for (int k = 0; k < uavs; ++k)
    if (by_uav[static_cast<std::size_t>(k)] < 0) {
      out.error = "no action for UAV " + std::to_string(k);
      return out;
    }
  out.actions = by_uav;
  return out;
}

namespace {

ChatTransport http_transport(const LlmOptions& o) {
  // scheme://host[:port][/prefix]
  const auto scheme_end = o.base_url.find("://") + 3;
  const auto path_start = o.base_url.find('/', scheme_end);
  const std::string origin =
      path_start == std::string::npos ? o.base_url : o.base_url.substr(0, path_start);
  std::string prefix = path_start == std::string::npos ? "" : o.base_url.substr(path_start);
  while (!prefix.empty() && prefix.back() == '/') prefix.pop_back();
  const char* key = std::getenv(o.api_key_env.c_str());
  const std::string api_key = key ? key : "";
  const double timeout = o.timeout_s;
  return [origin, prefix, api_key, timeout](const std::string& body) {
    httplib::Client cli(origin);
    if (!cli.is_valid())
      throw std::runtime_error("LLM endpoint " + origin +
                               ": this build cannot open it (https "
                               "needs OpenSSL support)");
    const auto secs = static_cast<time_t>(timeout);
    cli.set_read_timeout(secs, 0);
    cli.set_write_timeout(30, 0);
    cli.set_connection_timeout(30, 0);
    httplib::Headers headers;
    if (!api_key.empty()) headers.emplace("Authorization", "Bearer " + api_key);
    auto res = cli.Post(prefix + "/chat/completions", headers, body, "application/json");
    if (!res)
      throw std::runtime_error("LLM endpoint " + origin + ": " + httplib::to_string(res.error()));
    if (res->status != 200)
      throw std::runtime_error("LLM endpoint " + origin + ": HTTP " + std::to_string(res->status) +
                               ": " + res->body.substr(0, 300));
    return res->body;
  };
}

}  // namespace

LlmExpert::LlmExpert(const Scenario& scenario, LlmOptions options, ChatTransport transport)
    : scenario_(scenario),
      options_(std::move(options)),
      transport_(std::move(transport)),
      space_(scenario.params),
      fallback_(scenario) {
  options_.validate();
  if (!transport_ && !options_.cache_only) transport_ = http_transport(options_);
}

LlmReply LlmExpert::ask(const std::string& prompt) {
  const std::string key = api::sha256_hex(options_.model + "\n" + prompt);
  const std::filesystem::path file =
      options_.cache_dir.empty() ? std::filesystem::path()
                                 : std::filesystem::path(options_.cache_dir) / (key + ".json");
  if (!file.empty() && std::filesystem::exists(file)) {
    std::ifstream in(file);
    const json j = json::parse(in, nullptr, false);
    if (!j.is_discarded() && j.contains("content")) {
      return {j.value("reasoning_content", ""), j.value("content", ""), true};
    }
  }
  if (options_.cache_only)
    throw std::runtime_error("LLM cache miss for prompt " + key + " with llm.cache_only set");
  const json body = {{"model", options_.model},
                     {"messages", json::array({{{"role", "user"}, {"content", prompt}}})},
                     {"temperature", options_.temperature},
                     {"top_p", options_.top_p},
                     {"max_tokens", options_.max_tokens},
                     {"stream", false}};
  std::string last_error;
  for (int attempt = 0; attempt <= options_.http_retries; ++attempt) {
    if (attempt > 0)
      std::this_thread::sleep_for(
          std::chrono::milliseconds(static_cast<long>(options_.backoff_ms) << (attempt - 1)));
    try {
      const json reply = json::parse(transport_(body.dump()));
      const json& msg = reply.at("choices").at(0).at("message");
      LlmReply r;
      r.answer = msg.value("content", "");
      if (msg.contains("reasoning_content") && msg["reasoning_content"].is_string())
        r.reasoning = msg["reasoning_content"].get<std::string>();
      if (!file.empty()) {
        std::filesystem::create_directories(file.parent_path());
        std::ofstream out(file);
        out << json{{"model", options_.model},
                    {"prompt", prompt},
                    {"reasoning_content", r.reasoning},
                    {"content", r.answer}}
                   .dump(1);
      }
      return r;
    } catch (const std::exception& e) {
      last_error = e.what();
    }
  }
  throw std::runtime_error("LLM request failed after " + std::to_string(options_.http_retries + 1) +
                           " attempts: " + last_error);
}

LlmExpert::Decision LlmExpert::act(const std::vector<Vec2>& positions, int slot) {
  Decision d;
  const int K = static_cast<int>(scenario_.uavs.size());
  std::string prompt = build_prompt(scenario_, positions, slot);
  d.prompt_sha256 = api::sha256_hex(options_.model + "\n" + prompt);
  for (int attempt = 0; attempt <= options_.parse_retries; ++attempt) {
    ++d.attempts;
    const LlmReply r = ask(prompt);
    d.cached += r.cached ? 1 : 0;
    d.reasoning = r.reasoning;
    d.answer = r.answer;
    const ParsedActions p = parse_llm_actions(r.answer, K, space_);
    if (p.ok()) {
      d.actions = p.actions;
      d.error.clear();
      return d;
    }
    d.error = p.error;
    prompt += "\n\nYour previous answer could not be used (" + p.error +
              "). Answer again and end with exactly one line ACTIONS: [a_0, ..., a_" +
              std::to_string(K - 1) + "].\n";
  }
  d.fallback = true;
  d.actions = fallback_.act(positions);
  return d;
}

}  // namespace hetuav::train

// The LLM expert (the paper's DeepSeek-R1 expert) over any OpenAI-compatible chat-completions
// endpoint: a prompt builder (task, scenario, channel model, constraints, current state, action
// encoding, answer format), a regular-expression reply parser with a clear failure path and
// retries, and a response cache keyed by the SHA-256 of (model, prompt), so a dataset can be
// rebuilt without the LLM.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hetuav/model/scenario.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/policy/actions.hpp"

namespace hetuav::train {

struct LlmOptions {
  /// POST {base_url}/chat/completions. http:// always; https:// when built with OpenSSL.
  std::string base_url = "https://api.deepseek.com";
  std::string model = "deepseek-reasoner";
  std::string api_key_env = "HETUAV_LLM_API_KEY";  ///< environment variable with the key
  double temperature = 0.0;
  double top_p = 0.95;
  int max_tokens = 16384;
  double timeout_s = 900.0;  ///< per request (reasoning models think for minutes)
  int http_retries = 3;      ///< connection errors / 429 / 5xx, with backoff
  int parse_retries = 2;     ///< re-asks after an unparsable answer, then the fallback
  int backoff_ms = 1000;     ///< first HTTP retry delay, doubled per retry
  std::string cache_dir;     ///< where replies are cached; empty: no cache
  bool cache_only = false;   ///< never call the endpoint (a cache miss is an error)
  void validate() const;     ///< throws std::invalid_argument naming the field
};

struct LlmReply {
  std::string reasoning;  ///< the reply's reasoning_content (empty if the model has none)
  std::string answer;     ///< the reply's content
  bool cached = false;
};

struct ParsedActions {
  std::vector<int> actions;  ///< one per UAV when ok
  std::string error;         ///< why the answer could not be parsed; empty when ok
  bool ok() const { return error.empty(); }
};

/// The prompt for one decision (deterministic: the cache key depends on it).
std::string build_prompt(const Scenario& scenario, const std::vector<Vec2>& positions, int slot);
/// Accepts the last `ACTIONS: [i_0, ..., i_{K-1}]` line (action indices), or else one
/// `UAV k: speed_level L, direction D` line per UAV.
ParsedActions parse_llm_actions(const std::string& answer, int uavs, const ActionSpace& space);

/// A chat-completions call: (url path, JSON body) -> JSON reply text; throws on failure.
using ChatTransport = std::function<std::string(const std::string& body)>;

class LlmExpert {
 public:
  /// `transport` empty: HTTP to options.base_url.
  LlmExpert(const Scenario& scenario, LlmOptions options, ChatTransport transport = {});
  struct Decision {
    std::vector<int> actions;
    std::string prompt_sha256, reasoning, answer, error;
    int attempts = 0;
    int cached = 0;         ///< attempts answered from the cache
    bool fallback = false;  ///< no parsable answer: the heuristic expert's actions
  };
  Decision act(const std::vector<Vec2>& positions, int slot);
  /// One reply for a prompt, from the cache or the endpoint (cached afterwards).
  LlmReply ask(const std::string& prompt);

 private:
  Scenario scenario_;
  LlmOptions options_;
  ChatTransport transport_;
  ActionSpace space_;
  HeuristicExpert fallback_;
};

}  // namespace hetuav::train

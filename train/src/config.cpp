#include "hetuav/train/config.hpp"

#include <stdexcept>

#include "hetuav/precoding/baselines.hpp"

namespace hetuav::train {

using nlohmann::json;

namespace {

json actor_json(const ActorConfig& a) {
  return {{"d_model", a.d_model},         {"heads", a.heads}, {"layers", a.layers},
          {"feedforward", a.feedforward}, {"mlp", a.mlp},     {"actions", a.actions}};
}
ActorConfig actor_from(const json& j) {
  ActorConfig a;
  a.d_model = j.at("d_model").get<int>();
  a.heads = j.at("heads").get<int>();
  a.layers = j.at("layers").get<int>();
  a.feedforward = j.at("feedforward").get<int>();
  a.mlp = j.at("mlp").get<std::vector<int>>();
  a.actions = j.at("actions").get<int>();
  return a;
}

}  // namespace

json to_json(const TrainConfig& c) {
  return {{"preset", c.preset},
          {"scenario", c.scenario},
          {"out", c.out},
          {"seed", c.seed},
          {"threads", c.threads},
          {"precoder", {{"method", c.precoder}, {"max_iterations", c.precoder_max_iterations}}},
          {"collect",
           {{"expert", c.expert},
            {"episodes", c.expert_episodes},
            {"seed_base", c.expert_seed_base},
            {"epsilon", c.expert_epsilon},
            {"llm",
             {{"base_url", c.llm.base_url},
              {"model", c.llm.model},
              {"api_key_env", c.llm.api_key_env},
              {"temperature", c.llm.temperature},
              {"top_p", c.llm.top_p},
              {"max_tokens", c.llm.max_tokens},
              {"timeout_s", c.llm.timeout_s},
              {"http_retries", c.llm.http_retries},
              {"parse_retries", c.llm.parse_retries},
              {"backoff_ms", c.llm.backoff_ms},
              {"cache_dir", c.llm.cache_dir},
              {"cache_only", c.llm.cache_only}}}}},
          {"distill",
           {{"updates", c.distill_updates}, {"batch", c.distill_batch}, {"cql_beta", c.cql_beta}}},
          {"adapt",
           {{"episodes", c.adapt_episodes},
            {"batch", c.adapt_batch},
            {"updates_per_slot", c.updates_per_slot},
            {"buffer", c.buffer},
            {"seed_base", c.adapt_seed_base},
            {"checkpoint_every", c.checkpoint_every}}},
          {"sac",
           {{"actor", actor_json(c.sac.actor)},
            {"critic", actor_json(c.sac.critic)},
            {"lr_actor", c.sac.lr_actor},
            {"lr_critic", c.sac.lr_critic},
            {"lr_alpha", c.sac.lr_alpha},
            {"gamma", c.sac.gamma},
            {"tau", c.sac.tau},
            {"alpha_init", c.sac.alpha_init},
            {"target_entropy_ratio", c.sac.target_entropy_ratio},
            {"grad_clip", c.sac.grad_clip}}},
          {"export", {{"policy_name", c.policy_name}, {"policy_version", c.policy_version}}}};
}

json preset_json(const std::string& name) {
  TrainConfig c;  // the paper's values are the struct defaults
  c.preset = name;
  if (name == "paper") return to_json(c);
  if (name != "budget")
    throw std::invalid_argument("unknown preset '" + name + "' (paper, budget)");
  c.expert_episodes = 16;
  c.distill_updates = 500;
  c.distill_batch = 64;
  c.adapt_episodes = 12;
  c.adapt_batch = 64;
  c.buffer = 20000;
  c.checkpoint_every = 2;
  c.precoder_max_iterations = 10;
  c.sac.critic.layers = 1;
  c.sac.critic.feedforward = 128;
  c.sac.critic.mlp = {128, 128};
  return to_json(c);
}

TrainConfig load_config(const json& file, const std::string& preset) {
  if (!file.is_object()) throw std::invalid_argument("the configuration must be a JSON object");
  const std::string name = !preset.empty() ? preset : file.value("preset", std::string("budget"));
  json j = preset_json(name);
  j.merge_patch(file);
  j["preset"] = name;
  TrainConfig c;
  try {
    c.preset = name;
    c.scenario = j.at("scenario").get<std::string>();
    c.out = j.at("out").get<std::string>();
    c.seed = j.at("seed").get<std::uint64_t>();
    c.threads = j.at("threads").get<int>();
    c.precoder = j.at("precoder").at("method").get<std::string>();
    c.precoder_max_iterations = j.at("precoder").at("max_iterations").get<int>();
    const json& co = j.at("collect");
    c.expert = co.at("expert").get<std::string>();
    c.expert_episodes = co.at("episodes").get<int>();
    c.expert_seed_base = co.at("seed_base").get<std::uint64_t>();
    c.expert_epsilon = co.at("epsilon").get<double>();
    const json& l = co.at("llm");
    c.llm.base_url = l.at("base_url").get<std::string>();
    c.llm.model = l.at("model").get<std::string>();
    c.llm.api_key_env = l.at("api_key_env").get<std::string>();
    c.llm.temperature = l.at("temperature").get<double>();
    c.llm.top_p = l.at("top_p").get<double>();
    c.llm.max_tokens = l.at("max_tokens").get<int>();
    c.llm.timeout_s = l.at("timeout_s").get<double>();
    c.llm.http_retries = l.at("http_retries").get<int>();
    c.llm.parse_retries = l.at("parse_retries").get<int>();
    c.llm.backoff_ms = l.at("backoff_ms").get<int>();
    c.llm.cache_dir = l.at("cache_dir").get<std::string>();
    c.llm.cache_only = l.at("cache_only").get<bool>();
    const json& d = j.at("distill");
    c.distill_updates = d.at("updates").get<int>();
    c.distill_batch = d.at("batch").get<int>();
    c.cql_beta = d.at("cql_beta").get<double>();
    const json& a = j.at("adapt");
    c.adapt_episodes = a.at("episodes").get<int>();
    c.adapt_batch = a.at("batch").get<int>();
    c.updates_per_slot = a.at("updates_per_slot").get<int>();
    c.buffer = a.at("buffer").get<int>();
    c.adapt_seed_base = a.at("seed_base").get<std::uint64_t>();
    c.checkpoint_every = a.at("checkpoint_every").get<int>();
    const json& s = j.at("sac");
    c.sac.actor = actor_from(s.at("actor"));
    c.sac.critic = actor_from(s.at("critic"));
    c.sac.lr_actor = s.at("lr_actor").get<double>();
    c.sac.lr_critic = s.at("lr_critic").get<double>();
    c.sac.lr_alpha = s.at("lr_alpha").get<double>();
    c.sac.gamma = s.at("gamma").get<double>();
    c.sac.tau = s.at("tau").get<double>();
    c.sac.alpha_init = s.at("alpha_init").get<double>();
    c.sac.target_entropy_ratio = s.at("target_entropy_ratio").get<double>();
    c.sac.grad_clip = s.at("grad_clip").get<double>();
    const json& e = j.at("export");
    c.policy_name = e.at("policy_name").get<std::string>();
    c.policy_version = e.at("policy_version").get<std::string>();
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("configuration: ") + e.what());
  }
  c.validate();
  return c;
}

void TrainConfig::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("configuration: " + what);
  };
  require(!scenario.empty(), "scenario is empty");
  require(!out.empty(), "out is empty");
  require(threads >= 1 && threads <= 64, "threads must be in 1..64");
  require(is_precoder_method(precoder), "precoder.method must be s2dc, mrt, zf or direct");
  require(precoder_max_iterations >= 1, "precoder.max_iterations must be >= 1");
  require(expert == "heuristic" || expert == "llm", "collect.expert must be heuristic or llm");
  require(expert_episodes >= 1, "collect.episodes must be >= 1");
  require(expert_epsilon >= 0.0 && expert_epsilon <= 1.0, "collect.epsilon must be in [0, 1]");
  if (expert == "llm") llm.validate();
  require(distill_updates >= 0, "distill.updates must be >= 0");
  require(distill_batch >= 1, "distill.batch must be >= 1");
  require(cql_beta >= 0.0, "distill.cql_beta must be >= 0");
  require(adapt_episodes >= 0, "adapt.episodes must be >= 0");
  require(adapt_batch >= 1, "adapt.batch must be >= 1");
  require(updates_per_slot >= 0, "adapt.updates_per_slot must be >= 0");
  require(buffer >= adapt_batch, "adapt.buffer must be >= adapt.batch");
  require(checkpoint_every >= 1, "adapt.checkpoint_every must be >= 1");
  require(!policy_name.empty(), "export.policy_name is empty");
  try {
    sac.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("configuration: ") + e.what());
  }
}

}  // namespace hetuav::train

#include "hetuav/train/config.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hetuav/precoding/baselines.hpp"

namespace hetuav {
// The network's shape (the token width `features` is the model's, not a training choice).
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ActorConfig, d_model, heads, layers, feedforward,
                                                mlp, actions)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ScaPlannerOptions, iterations, tolerance,
                                                coverage_weight, energy_weight_scale,
                                                curvature_initial, ipopt_max_iterations)
}  // namespace hetuav

namespace hetuav::train {

using nlohmann::json;

// The sections whose JSON keys are their members' names map through nlohmann's macros (a key
// the file leaves out keeps the preset's value, which the merge below always supplies).
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(LlmOptions, base_url, model, api_key_env,
                                                temperature, top_p, max_tokens, timeout_s,
                                                http_retries, parse_retries, backoff_ms, cache_dir,
                                                cache_only)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SacConfig, actor, critic, lr_actor, lr_critic,
                                                lr_alpha, gamma, tau, alpha_init,
                                                target_entropy_ratio, grad_clip)

namespace {

// Every key of `file` must be one of the preset's (same nesting): a misspelt key is an error,
// not a silently ignored setting.
void check_known_keys(const json& file, const json& known, const std::string& at) {
  for (const auto& [key, value] : file.items()) {
    const std::string path = at.empty() ? key : at + "." + key;
    if (!known.contains(key)) throw std::invalid_argument("configuration: unknown key " + path);
    if (value.is_object() && known[key].is_object()) check_known_keys(value, known[key], path);
  }
}

}  // namespace

json teacher_json(const TeacherSpec& t) {
  json j = {{"teacher", t.planner}};
  if (t.planner == "sca") j["sca"] = t.sca;
  return j;
}

static json candidates_json(const TrainConfig& c) {
  json a = json::array();
  for (const auto& t : c.teacher_candidates) a.push_back(teacher_json(t));
  return a;
}

// Arrays are not merged key by key, so a candidate's keys are checked here.
TeacherSpec teacher_from_json(const json& j, const std::string& at) {
  if (!j.is_object()) throw std::invalid_argument("configuration: " + at + " must be an object");
  check_known_keys(j, teacher_json(TeacherSpec{}), at);
  TeacherSpec t;
  t.planner = j.value("teacher", t.planner);
  if (j.contains("sca")) {
    json o = json(t.sca);
    o.merge_patch(j.at("sca"));
    t.sca = o.get<ScaPlannerOptions>();
  }
  return t;
}

std::string TeacherSpec::describe() const {
  if (planner != "sca") return planner;
  char s[200];
  std::snprintf(s, sizeof s, "sca(coverage_weight %g, energy_weight_scale %g, iterations %d)",
                sca.coverage_weight, sca.energy_weight_scale, sca.iterations);
  return s;
}

void TeacherSpec::validate() const {
  if (planner != "sca" && planner != "heuristic" && planner != "best")
    throw std::invalid_argument("teacher must be sca, heuristic or best");
  sca.validate();
}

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
            {"llm", c.llm}}},
          {"distill",
           {{"updates", c.distill_updates}, {"batch", c.distill_batch}, {"cql_beta", c.cql_beta}}},
          {"adapt",
           {{"episodes", c.adapt_episodes},
            {"batch", c.adapt_batch},
            {"updates_per_slot", c.updates_per_slot},
            {"buffer", c.buffer},
            {"seed_base", c.adapt_seed_base},
            {"checkpoint_every", c.checkpoint_every},
            {"critic_warmup_episodes", c.critic_warmup_episodes}}},
          {"sac", c.sac},
          {"dagger",
           {{"teacher", c.teacher.planner},
            {"sca", c.teacher.sca},
            {"iterations", c.dagger_iterations},
            {"episodes", c.dagger_episodes},
            {"beta", c.dagger_beta},
            {"beta_decay", c.dagger_beta_decay},
            {"epsilon", c.dagger_epsilon},
            {"start_jitter_m", c.dagger_jitter_m},
            {"epochs", c.dagger_epochs},
            {"batch", c.dagger_batch},
            {"lr", c.dagger_lr},
            {"shared_actor", c.dagger_shared_actor},
            {"observation", TokenLayout{c.dagger_observation}.name()},
            {"select_seeds", c.dagger_select_seeds},
            {"seed_base", c.dagger_seed_base}}},
          {"teachers", {{"seeds", c.teacher_seeds}, {"candidates", candidates_json(c)}}},
          {"export", {{"policy_name", c.policy_name}, {"policy_version", c.policy_version}}}};
}

json preset_json(const std::string& name) {
  TrainConfig c;  // the paper's values are the struct defaults
  c.preset = name;
  // The candidates the teachers stage measures: the heuristic expert and the SCA planner over
  // a grid of its surrogate's weights (coverage against energy).
  c.teacher_candidates.push_back(TeacherSpec{"heuristic", {}});
  for (const double cov : {0.25, 1.0, 4.0})
    for (const double en : {0.5, 1.0, 2.0}) {
      TeacherSpec t;
      t.sca.coverage_weight = cov;
      t.sca.energy_weight_scale = en;
      c.teacher_candidates.push_back(t);
    }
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
  check_known_keys(file, j, "");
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
    c.llm = co.at("llm").get<LlmOptions>();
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
    c.critic_warmup_episodes = a.at("critic_warmup_episodes").get<int>();
    c.sac = j.at("sac").get<SacConfig>();
    const json& g = j.at("dagger");
    c.teacher.planner = g.at("teacher").get<std::string>();
    c.teacher.sca = g.at("sca").get<ScaPlannerOptions>();
    c.dagger_iterations = g.at("iterations").get<int>();
    c.dagger_episodes = g.at("episodes").get<int>();
    c.dagger_beta = g.at("beta").get<double>();
    c.dagger_beta_decay = g.at("beta_decay").get<double>();
    c.dagger_epsilon = g.at("epsilon").get<double>();
    c.dagger_jitter_m = g.at("start_jitter_m").get<double>();
    c.dagger_epochs = g.at("epochs").get<int>();
    c.dagger_batch = g.at("batch").get<int>();
    c.dagger_lr = g.at("lr").get<double>();
    c.dagger_shared_actor = g.at("shared_actor").get<bool>();
    const auto layout = g.at("observation").get<std::string>();
    const auto version = TokenLayout::version_named(layout);
    if (!version)
      throw std::invalid_argument(
          "configuration: dagger.observation must be hetuav-tokens-v1 or "
          "hetuav-tokens-v2, got '" +
          layout + "'");
    c.dagger_observation = *version;
    c.dagger_select_seeds = g.at("select_seeds").get<std::vector<std::uint64_t>>();
    c.dagger_seed_base = g.at("seed_base").get<std::uint64_t>();
    const json& te = j.at("teachers");
    c.teacher_seeds = te.at("seeds").get<std::vector<std::uint64_t>>();
    c.teacher_candidates.clear();
    for (std::size_t i = 0; i < te.at("candidates").size(); ++i)
      c.teacher_candidates.push_back(teacher_from_json(
          te.at("candidates")[i], "teachers.candidates[" + std::to_string(i) + "]"));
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
  require(critic_warmup_episodes >= 0, "adapt.critic_warmup_episodes must be >= 0");
  require(!policy_name.empty(), "export.policy_name is empty");
  auto teacher_ok = [&](const TeacherSpec& t, const std::string& at) {
    try {
      t.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("configuration: " + at + e.what());
    }
  };
  teacher_ok(teacher, "dagger.");
  for (std::size_t i = 0; i < teacher_candidates.size(); ++i) {
    const std::string at = "teachers.candidates[" + std::to_string(i) + "]";
    require(teacher_candidates[i].planner != "best", at + ".teacher must name a planner");
    teacher_ok(teacher_candidates[i], at + ".");
  }
  require(!teacher_seeds.empty(), "teachers.seeds is empty");
  require(dagger_iterations >= 0, "dagger.iterations must be >= 0");
  // Rollout e of round i draws from seed_base + 1000 i + e: more would reuse the next round's.
  require(dagger_episodes >= 1 && dagger_episodes <= 1000, "dagger.episodes must be in 1..1000");
  require(dagger_beta >= 0.0 && dagger_beta <= 1.0, "dagger.beta must be in [0, 1]");
  require(dagger_beta_decay >= 0.0 && dagger_beta_decay <= 1.0,
          "dagger.beta_decay must be in [0, 1]");
  require(dagger_epsilon >= 0.0 && dagger_epsilon <= 1.0, "dagger.epsilon must be in [0, 1]");
  require(dagger_jitter_m >= 0.0 && std::isfinite(dagger_jitter_m),
          "dagger.start_jitter_m must be finite and >= 0");
  require(dagger_epochs >= 0, "dagger.epochs must be >= 0");
  require(dagger_batch >= 1, "dagger.batch must be >= 1");
  require(dagger_lr > 0.0 && std::isfinite(dagger_lr), "dagger.lr must be finite and > 0");
  try {
    sac.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("configuration: ") + e.what());
  }
}

}  // namespace hetuav::train

// The training configuration (JSON): a preset (`paper` or `budget`) with a file's fields merged
// over it (RFC 7396 merge patch). Every field has a documented default; validate() names the
// first bad one. The paper preset has the paper's values (lr 5e-4, gamma 0.99, N_upd 500, batch
// 512 distill / 1024 online, N_epi 5000, 250 expert episodes, 3-layer Transformer critics); the
// budget preset finishes on a 2-core machine (see train/README.md for its wall time).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "hetuav/planning/sca_planner.hpp"
#include "hetuav/train/llm_expert.hpp"
#include "hetuav/train/sac.hpp"

namespace hetuav::train {

/// A state-based planner to learn from: the SCA planner (with its options) or the heuristic
/// expert (whose targets follow from the scenario's fixed start, so for a scenario policy it is a
/// function of the positions alone).
struct TeacherSpec {
  std::string planner = "sca";   ///< sca | heuristic
  ScaPlannerOptions sca;         ///< the SCA planner's options (planner sca)
  std::string describe() const;  ///< e.g. "sca(coverage_weight 1, energy_weight_scale 2, ...)"
  void validate() const;         ///< throws std::invalid_argument naming the bad field
};

struct TrainConfig {
  std::string preset = "budget";
  std::string scenario = "paper-4uav";  ///< a name in scenarios/ or a JSON file
  std::string out = "runs/paper-4uav";  ///< dataset, checkpoints, logs, exported policy
  std::uint64_t seed = 1;               ///< network initialisation, sampling and replay
  int threads = 1;                      ///< LibTorch intra-op threads
  // The precoder of the reward (S2DC by default, as in the paper).
  std::string precoder = "s2dc";
  int precoder_max_iterations = 30;
  // collect
  std::string expert = "heuristic";  ///< heuristic | llm
  int expert_episodes = 250;
  std::uint64_t expert_seed_base = 1000;  ///< episode e uses channel seed base + e
  double expert_epsilon = 0.1;            ///< per UAV and slot: a uniform random action instead
  LlmOptions llm;
  // distill (offline: discrete CQL + SAC actor loss)
  int distill_updates = 500;  ///< N_upd per agent
  int distill_batch = 512;
  double cql_beta = 1.0;
  // adapt (online ISAC, or from scratch)
  int adapt_episodes = 5000;  ///< N_epi
  int adapt_batch = 1024;
  int updates_per_slot = 1;  ///< gradient steps per agent per environment slot
  int buffer = 100000;       ///< per-agent replay capacity
  std::uint64_t adapt_seed_base = 2000;
  int checkpoint_every = 10;  ///< episodes
  /// Episodes at the start of an online run in which only the critics learn (the actor is
  /// fixed): for a run from a trained actor (finetune from the DAgger student). 0: none.
  int critic_warmup_episodes = 0;
  SacConfig sac;
  // dagger (distillation from the student's own states; train/include/hetuav/train/dagger.hpp)
  TeacherSpec teacher;             ///< dagger.teacher (planner name) and dagger.sca
  int dagger_iterations = 12;      ///< rounds of rollout, labelling, aggregation and training
  int dagger_episodes = 24;        ///< rollouts per round
  double dagger_beta = 0.5;        ///< teacher share of round 1's slots (round 0: the teacher's)
  double dagger_beta_decay = 0.5;  ///< the share is multiplied by this every further round
  double dagger_epsilon = 0.1;     ///< per UAV and slot: a uniform allowed move instead
  double dagger_jitter_m = 30.0;   ///< rollouts start within this radius of the scenario's start
  int dagger_epochs = 6;           ///< passes over the aggregate per round
  int dagger_batch = 128;
  double dagger_lr = 1e-3;
  /// One actor for every UAV, trained on all their labels (heterogeneity through the self
  /// token's coverage and capacity); exported as one agent. false: one actor per UAV.
  bool dagger_shared_actor = false;
  /// The students' token layout (dagger.observation: hetuav-tokens-v1 | hetuav-tokens-v2).
  TokenVersion dagger_observation = TokenVersion::kV2;
  /// After every round the greedy student flies the scenario on these channel seeds (rewards
  /// from the configured precoder); the best round is kept as dagger/best.pt. Empty: no
  /// selection. Keep them apart from the seeds the policies are reported on.
  std::vector<std::uint64_t> dagger_select_seeds = {600, 601};
  std::uint64_t dagger_seed_base = 3000;  ///< rollout e of round i draws from base + 1000 i + e
  // teachers (the stage that measures candidate teachers on their own episodes)
  std::vector<TeacherSpec> teacher_candidates;            ///< default: see preset_json
  std::vector<std::uint64_t> teacher_seeds = {500, 501};  ///< channel seeds of those episodes
  // export
  std::string policy_name = "paper-4uav";
  std::string policy_version = "1.0.0";
  void validate() const;
};

/// A teacher from its JSON form {"teacher": NAME, "sca": {options over the defaults}}; `at` names
/// it in errors (unknown keys, bad values).
TeacherSpec teacher_from_json(const nlohmann::json& j, const std::string& at);
/// The JSON form teacher_from_json reads.
nlohmann::json teacher_json(const TeacherSpec& t);

/// The named preset's values as JSON.
nlohmann::json preset_json(const std::string& name);
/// preset (file's "preset" field, or `preset` when given) merged with the file's fields.
TrainConfig load_config(const nlohmann::json& file, const std::string& preset = "");
nlohmann::json to_json(const TrainConfig& c);

}  // namespace hetuav::train

// The training configuration (JSON): a preset (`paper` or `budget`) with a file's fields merged
// over it (RFC 7396 merge patch). Every field has a documented default; validate() names the
// first bad one. The paper preset has the paper's values (lr 5e-4, gamma 0.99, N_upd 500, batch
// 512 distill / 1024 online, N_epi 5000, 250 expert episodes, 3-layer Transformer critics); the
// budget preset finishes on a 2-core machine (see train/README.md for its wall time).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "hetuav/train/llm_expert.hpp"
#include "hetuav/train/sac.hpp"

namespace hetuav::train {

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
  SacConfig sac;
  // export
  std::string policy_name = "paper-4uav";
  std::string policy_version = "1.0.0";
  void validate() const;
};

/// The named preset's values as JSON.
nlohmann::json preset_json(const std::string& name);
/// preset (file's "preset" field, or `preset` when given) merged with the file's fields.
TrainConfig load_config(const nlohmann::json& file, const std::string& preset = "");
nlohmann::json to_json(const TrainConfig& c);

}  // namespace hetuav::train

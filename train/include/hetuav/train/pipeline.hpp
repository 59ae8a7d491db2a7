// The LLM-HeMARL pipeline stages over a TrainConfig. Files under config.out:
//   dataset[-SHARD].jsonl   expert transitions (replay.hpp documents the format)
//   llm-log[-SHARD].jsonl   per LLM decision: prompt hash, reasoning, answer, attempts, fallback
//   distilled.pt, distill.csv         CQL distillation checkpoint and log
//   dagger/{checkpoint.pt,data.pt,dagger.csv}   DAgger: actors, labelled states, per-round log
//   <run>/checkpoint.pt, <run>/adapt.csv   online ISAC (run = guided | scratch), resumable
//   policies/<name>.{json,safetensors}     exported policies
//   eval/                                  hetuav-sim outputs of the comparison
#pragma once

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "hetuav/train/config.hpp"

namespace hetuav::train {

/// Expert episodes e with e % shards == shard (channel seed expert_seed_base + e).
void collect(const TrainConfig& c, std::ostream& log, int shard = 0, int shards = 1);
/// Discrete CQL + SAC actor loss per UAV on every dataset*.jsonl under out.
void distill(const TrainConfig& c, std::ostream& log);
/// Every teachers.candidates planner flown greedily from the scenario's start on teachers.seeds
/// (rewards from the configured precoder) -> out/teachers/summary.{md,json}, the strongest named.
void measure_teachers(const TrainConfig& c, std::ostream& log);
/// DAgger from the configured teacher (dagger.teacher) into the team's actors: round 0 labels
/// the teacher's own rollouts, every later round rolls out the teacher/student mixture, labels
/// the visited states, aggregates and retrains (masked cross-entropy). Writes
/// out/dagger/{checkpoint.pt,data.pt,dagger.csv}; resumes from them when they exist.
void dagger(const TrainConfig& c, std::ostream& log);
/// Why imitation stalls: UAV `uav`'s labelled states of a DAgger data file, the first
/// `holdout_from` for training and the rest (later rounds) held out; fresh actors of three sizes
/// on two feature sets (v1; offsets in units of the UAV's coverage radius), `epochs` passes each
/// -> held-out top-1 agreement against the majority-move rate, out/agreement/uavK-Eepochs.md.
/// `sizes` (small, paper, wide) limits the networks; empty: all three.
void agreement_study(const TrainConfig& c, const std::filesystem::path& data_file, int uav,
                     int holdout_from, int epochs, const std::vector<std::string>& sizes,
                     std::ostream& log);
/// Online ISAC: run "guided" starts from distilled.pt, run "scratch" from random networks
/// (the ISAC-S2DC baseline), "masac" from random networks with one replay buffer shared by all
/// UAVs (MASAC-S2DC), "isac-coupled" / "masac-coupled" from random networks acting over
/// movement x precoding codebook (hetuav/codebook.hpp; the paper's ISAC and MASAC, no S2DC).
/// Continues from <run>/checkpoint.pt when it exists.
void adapt(const TrainConfig& c, const std::string& run, std::ostream& log);
/// Exports the actors of a checkpoint (distilled.pt or <run>/checkpoint.pt) as a policy; the
/// written file is loaded back (the loader checks the LibTorch test vectors on the Eigen engine).
std::filesystem::path export_policy(const TrainConfig& c, const std::filesystem::path& checkpoint,
                                    const std::string& name, std::ostream& log);
/// Episodes of the scenario for `seeds`: every exported policy under out/policies plus the
/// heuristic expert, the SCA planner, hover and random, each into out/eval/<policy> and
/// out/eval/baselines; then merge_eval. Greedy episodes of a coupled run's checkpoint
/// (OUT/RUN/checkpoint.pt) on `seeds`, precoding from the codebook its agents pick ->
/// OUT/eval/RUN/summary.{json,md} (the harness's format).
void eval_coupled(const TrainConfig& c, const std::string& run,
                  const std::vector<std::uint64_t>& seeds, std::ostream& log);
void evaluate(const TrainConfig& c, const std::vector<std::uint64_t>& seeds,
              const std::vector<std::string>& policies, std::ostream& log);

/// Merges those outputs into out/eval as one hetuav-sim run (summary.json with the policies
/// named, per-slot JSONL, scenario.json, summary.md), so `scripts/plot run out/eval` plots all.
void merge_eval(const TrainConfig& c, const std::vector<std::string>& policies, std::ostream& log);

}  // namespace hetuav::train

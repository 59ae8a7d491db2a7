// Replay buffers (one per agent: the paper's ISAC keeps heterogeneous UAVs' experience apart)
// and the expert dataset file.
//
// Dataset file (JSON lines, `hetuav-transitions-v1`): the first line is a header
//   {"format":"hetuav-transitions-v1","scenario":NAME,"uavs":K,"source":"heuristic"|"llm:MODEL",
//    "precoder":METHOD}
// then one line per slot of an expert episode:
//   {"episode":E,"seed":S,"slot":T,"positions":[[x,y],...K],"actions":[a_0..a_K-1],
//    "rewards":[r_0..r_K-1],"next_positions":[[x,y],...],"done":BOOL,"r_sr":..,"energy_j":..,
//    "objective":..,"precode_status":STRING,"source":STRING}
// Each line holds K per-UAV transitions (s_k, a_k, r_k, s'_k): the observation s_k is UAV k's
// token set (core's encode_observation) of the scenario with the UAVs at `positions`, so the
// file stays small and the one observation encoder is the only place tokens are made.
#pragma once

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "hetuav/policy/observation.hpp"
#include "hetuav/train/sac.hpp"

namespace hetuav::train {

class ReplayBuffer {
 public:
  ReplayBuffer(int capacity, int tokens, int features);
  void push(const TokenMatrix& s, int a, double r, const TokenMatrix& s2, bool done);
  int size() const { return size_; }
  int capacity() const { return capacity_; }
  /// Uniform sample with replacement of `batch` transitions.
  Batch sample(int batch, std::mt19937_64& rng) const;
  void save(torch::serialize::OutputArchive& ar) const;
  void load(torch::serialize::InputArchive& ar);

 private:
  int capacity_, tokens_, features_;
  int size_ = 0, next_ = 0;
  torch::Tensor s_, a_, r_, s2_, done_;
};

struct Transition {
  int episode = 0;
  std::uint64_t seed = 0;
  int slot = 0;
  std::vector<Vec2> positions, next_positions;
  std::vector<int> actions;
  /// The moves that led to `positions` (empty at an episode's start); read by v2 tokens only and
  /// not written to dataset files (the offline datasets are v1).
  std::vector<int> previous_actions;
  std::vector<double> rewards;
  bool done = false;
  double r_sr = 0.0, energy_j = 0.0, objective = 0.0;
  std::string precode_status, source;
};

struct DatasetHeader {
  std::string scenario, source, precoder;
  int uavs = 0;
};

/// Appends to / reads the dataset file. read_dataset throws std::runtime_error naming the file
/// and line on a malformed line or a header that does not match `expect_uavs` (when > 0).
void write_dataset_header(std::ostream& out, const DatasetHeader& h);
void write_transition(std::ostream& out, const Transition& t);
std::vector<Transition> read_dataset(const std::filesystem::path& path, DatasetHeader* header,
                                     int expect_uavs = 0);

/// Pushes the K per-UAV transitions of `t` into buffers[k], or all into buffers[0] when there is
/// one shared buffer (MASAC), the observations in `layout` (v2: s after t.previous_actions, s'
/// after t.actions, which must then be movements); any other buffer count throws
/// std::invalid_argument.
void push_transitions(const Scenario& scenario, const Transition& t,
                      std::vector<ReplayBuffer>& buffers, const TokenLayout& layout = {});

}  // namespace hetuav::train

// Distillation from the student's own states (DAgger, Ross et al. 2011): roll out a mixture of
// the teacher and the current student, label every visited state with the teacher's actions,
// add the labels to everything collected before, retrain the student on the aggregate, repeat.
// No precoder runs in this loop: the states follow from the moves alone (the trajectory does not
// depend on the channels), and the labels come from a planner.
//
// The pieces here (safe choice, labelling, rollouts, masked cross-entropy) are the stage's
// building blocks; the stage itself is hetuav::train::dagger (pipeline.hpp).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "hetuav/model/scenario.hpp"
#include "hetuav/policy/observation.hpp"
#include "hetuav/train/nets.hpp"

namespace hetuav::train {

/// A state-based teacher: the swarm's moves for the UAVs at `positions` (one per UAV), each among
/// the safe choices of policy/safe_actions.hpp (the SCA planner's rounding and the heuristic
/// expert's move rule both keep to them).
using Teacher = std::function<std::vector<int>(const std::vector<Vec2>& positions)>;

/// UAV k's choice given its mask of allowed moves (`positions`: the swarm where it is now,
/// `previous_moves`: every UAV's move of the last slot, empty at an episode's start).
using Chooser =
    std::function<int(std::size_t k, const std::vector<Vec2>& positions,
                      const std::vector<int>& previous_moves, const std::vector<char>& allowed)>;

/// The swarm's actions, each UAV choosing among its safe choices (SafeActions::choices: the UAVs
/// in index order, the decided ones at their next positions), as /v1/plan does. An action a
/// moves by a / per_move (coupled actions carry a codebook entry too). Throws std::logic_error
/// when `choose` returns a move outside the mask.
std::vector<int> choose_safely(const Scenario& sc, const std::vector<Vec2>& positions,
                               const std::vector<int>& previous_moves, const Chooser& choose,
                               int per_move = 1);

/// One UAV's labelled states: its tokens, the teacher's move and the moves it could choose.
struct ImitationSet {
  int tokens = 0;                  ///< rows per observation (UAVs + GTs + Eves of the scenario)
  int moves = 0;                   ///< size of the action space
  int features = kTokenFeatures;   ///< columns per token (the layout's)
  std::vector<float> x;            ///< size() * tokens * features, row-major
  std::vector<std::int64_t> y;     ///< the teacher's move per state
  std::vector<std::uint8_t> mask;  ///< size() * moves: 1 where the move was allowed

  ImitationSet() = default;
  ImitationSet(int tokens_per_state, int move_count, int token_features = kTokenFeatures)
      : tokens(tokens_per_state), moves(move_count), features(token_features) {}
  int size() const { return static_cast<int>(y.size()); }
  void append(const ImitationSet& other);  ///< throws std::invalid_argument on other shapes
  void save(torch::serialize::OutputArchive& ar) const;
  void load(torch::serialize::InputArchive& ar);
};

/// Labels one state: appends to data[k], for every UAV k, its observation (in `layout`) at
/// `positions` after `previous_moves`, the teacher's move teacher_moves[k] and its safe choices
/// (the UAVs before k at the teacher's next positions). Throws std::invalid_argument when the
/// teacher's move is not among the choices (then nothing is added).
void label_state(const Scenario& sc, const std::vector<Vec2>& positions,
                 const std::vector<int>& previous_moves, const std::vector<int>& teacher_moves,
                 std::vector<ImitationSet>& data, const TokenLayout& layout = {});

struct RolloutOptions {
  double beta = 0.0;            ///< per slot: the teacher's moves with this probability
  double epsilon = 0.0;         ///< per UAV and slot: a uniform allowed move instead
  double start_jitter_m = 0.0;  ///< starts drawn uniformly within this radius of the scenario's
  std::uint64_t seed = 0;       ///< the episode's draws (starts, mixture, exploration)
  int slots = 0;                ///< 0: the scenario's
  TokenLayout layout;           ///< the observations' layout (the sets' features)
};

/// One episode of the mixture: every visited state (the slot's positions before the move) is
/// labelled into `data` (label_state); the swarm then moves by the teacher's actions (with
/// probability beta), else by `student`'s, each UAV's replaced by a uniform allowed move with
/// probability epsilon. Returns the number of states labelled.
int rollout_and_label(const Scenario& sc, const Teacher& teacher, const Chooser& student,
                      const RolloutOptions& options, std::vector<ImitationSet>& data);

/// Start positions within `radius_m` of the scenario's (uniform in the disc, then clamped into the
/// area; no pair closer than d_c; the scenario's own when 200 draws fail).
std::vector<Vec2> jittered_starts(const Scenario& sc, double radius_m, std::uint64_t seed);

struct ImitationStats {
  double loss = 0.0;       ///< mean masked cross-entropy over the epochs' batches
  double agreement = 0.0;  ///< top-1 agreement with the labels over the epochs' batches
};

/// Cross-entropy between the teacher's move and the actor's softmax over the allowed moves only
/// (the disallowed logits are masked out, as at inference), mean over the batch.
torch::Tensor masked_cross_entropy(const torch::Tensor& logits, const torch::Tensor& labels,
                                   const torch::Tensor& allowed);

/// `epochs` passes over `data` in shuffled batches of the masked cross-entropy.
ImitationStats imitation_epochs(TokenNet& actor, torch::optim::Optimizer& optimiser,
                                const ImitationSet& data, int epochs, int batch,
                                std::mt19937_64& rng, double grad_clip);

/// Share of `data`'s states where the actor's best allowed move is the teacher's (0 when empty).
double imitation_agreement(TokenNet& actor, const ImitationSet& data);

}  // namespace hetuav::train

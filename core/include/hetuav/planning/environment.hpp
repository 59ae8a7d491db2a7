// The episode environment (docs/model.md section 10): reset / step with moves, area clipping,
// collision reversion, association, precoding, rewards and per-slot metrics.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "hetuav/model/scenario.hpp"
#include "hetuav/policy/actions.hpp"
#include "hetuav/precoding/precoder.hpp"

namespace hetuav {

struct EnvState {
  int slot = 0;  ///< slots already played
  std::vector<Vec2> uav_positions;
  /// The action indices of the last slot played (the commanded moves, before clipping or
  /// reversion); empty before the first.
  std::vector<int> previous_moves;
};

struct StepResult {
  int slot = 0;                   ///< index of the slot just played (0-based)
  std::vector<Action> actions;    ///< decoded actions
  std::vector<Vec2> positions;    ///< positions after the move
  std::vector<bool> out_of_area;  ///< per UAV: the move was clipped to the border
  std::vector<bool> collision;    ///< per UAV: the move was reverted
  std::vector<double> energy_j;   ///< per UAV E_k(t)
  std::vector<double> rewards;    ///< per UAV r_k
  double r_sr = 0.0;              ///< sum of S_i over served GTs
  double r_ec = 0.0;              ///< -sum_k E_k(t)
  double objective = 0.0;         ///< F of the slot
  int served = 0;                 ///< served GT count
  PrecodeReport precode;          ///< the precoder's report for this slot
  bool done = false;              ///< the episode has ended (slot + 1 == N_T)
};

struct EpisodeTotals {
  double cumulative_secrecy = 0.0;  ///< sum over slots of r_sr, bit/s/Hz
  double cumulative_objective = 0.0;
  double energy_j = 0.0;
  double reward = 0.0;  ///< sum over slots and UAVs of r_k / N_K (mean UAV return)
  int collisions = 0;   ///< UAV-slot collision flags
  int out_of_area = 0;  ///< UAV-slot out-of-area flags
};

class Environment {
 public:
  /// Takes the precoder to call every slot (shared, not owned exclusively).
  Environment(Scenario scenario, std::shared_ptr<Precoder> precoder);

  /// Starts an episode: UAVs at the scenario's start, channels from `seed`.
  const EnvState& reset(std::uint64_t seed);
  /// Plays one slot. Throws std::invalid_argument on a wrong number of actions or an index
  /// outside the action space, std::logic_error after the episode ended or before reset.
  StepResult step(const std::vector<int>& actions);

  const Scenario& scenario() const { return scenario_; }
  const ActionSpace& action_space() const { return actions_; }
  const EnvState& state() const { return state_; }
  const EpisodeTotals& totals() const { return totals_; }
  bool done() const { return state_.slot >= scenario_.params.slots; }
  std::uint64_t seed() const { return seed_; }
  /// The precoding problem of the current positions for a slot (channels keyed by seed, slot).
  PrecodingProblem problem_at(const std::vector<Vec2>& positions, int slot) const;

 private:
  Scenario scenario_;
  std::shared_ptr<Precoder> precoder_;
  ActionSpace actions_;
  EnvState state_;
  EpisodeTotals totals_;
  std::uint64_t seed_ = 0;
  bool started_ = false;
  Precoders last_precoders_;
  std::vector<std::vector<int>> last_served_;
};

/// Moves of one slot (pure function, exposed for tests): applies each action, clips to the area
/// (flagging out_of_area), then reverts every UAV of a pair closer than d_c (flagging both)
/// until no pair is closer than d_c.
struct MoveResult {
  std::vector<Vec2> positions;
  std::vector<bool> out_of_area;
  std::vector<bool> collision;
};
/// Where an action takes a UAV in one slot before clipping: u + v dt (direction).
Vec2 move_target(const ModelParams& params, const Vec2& position, const Action& action);
/// A point clipped into the area [0, D]^2.
Vec2 clip_to_area(const ModelParams& params, const Vec2& p);
MoveResult apply_moves(const ModelParams& params, const std::vector<Vec2>& positions,
                       const std::vector<Action>& actions);

/// The warm start of a slot: the previous slot's precoders carried over to the new association
/// (the common stream of each UAV and the private stream of every GT the same UAV still serves;
/// GTs it did not serve before start at zero). `before` may be empty (then all zero).
Precoders carry_over(const PrecodingProblem& now,
                     const std::vector<std::vector<int>>& served_before, const Precoders& before);

}  // namespace hetuav

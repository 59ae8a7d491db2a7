#include "hetuav/planning/environment.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "hetuav/model/association.hpp"
#include "hetuav/model/channel.hpp"
#include "hetuav/model/energy.hpp"

namespace hetuav {

Vec2 move_target(const ModelParams& params, const Vec2& position, const Action& action) {
  return position + action.speed_mps * params.slot_s * direction_vector(action.direction);
}

Vec2 clip_to_area(const ModelParams& params, const Vec2& p) {
  const double D = params.area_m;
  return {std::clamp(p.x(), 0.0, D), std::clamp(p.y(), 0.0, D)};
}

MoveResult apply_moves(const ModelParams& params, const std::vector<Vec2>& positions,
                       const std::vector<Action>& actions) {
  if (positions.size() != actions.size())
    throw std::invalid_argument("apply_moves: one action per UAV is required");
  const std::size_t K = positions.size();
  MoveResult m;
  m.positions.resize(K);
  m.out_of_area.assign(K, false);
  m.collision.assign(K, false);
  for (std::size_t k = 0; k < K; ++k) {
    const Vec2 target = move_target(params, positions[k], actions[k]);
    const Vec2 clipped = clip_to_area(params, target);
    m.out_of_area[k] = clipped != target;
    m.positions[k] = clipped;
  }
  // Revert both UAVs of every pair closer than d_c; a revert can create a new close pair with a
  // third UAV, so repeat until stable (at most K rounds: each round reverts at least one UAV).
  bool changed = true;
  while (changed) {
    changed = false;
    for (std::size_t a = 0; a < K; ++a)
      for (std::size_t b = a + 1; b < K; ++b) {
        if ((m.positions[a] - m.positions[b]).norm() >= params.collision_m) continue;
        const bool moved_a = m.positions[a] != positions[a];
        const bool moved_b = m.positions[b] != positions[b];
        if (!moved_a && !moved_b) continue;  // already this close before the slot
        m.positions[a] = positions[a];
        m.positions[b] = positions[b];
        m.collision[a] = m.collision[b] = true;
        changed = true;
      }
  }
  return m;
}

Environment::Environment(Scenario scenario, std::shared_ptr<Precoder> precoder)
    : scenario_(std::move(scenario)), precoder_(std::move(precoder)), actions_(scenario_.params) {
  scenario_.validate();
  if (!precoder_) throw std::invalid_argument("Environment: a precoder is required");
}

const EnvState& Environment::reset(std::uint64_t seed) {
  seed_ = seed;
  started_ = true;
  state_.slot = 0;
  state_.uav_positions.clear();
  state_.previous_moves.clear();
  for (const auto& u : scenario_.uavs) state_.uav_positions.push_back(u.position);
  totals_ = {};
  last_precoders_.clear();
  last_served_.clear();
  return state_;
}

PrecodingProblem Environment::problem_at(const std::vector<Vec2>& positions, int slot) const {
  const auto& sc = scenario_;
  ChannelSet ch = generate_channels(sc.params, positions, sc.gts, sc.eves, seed_,
                                    static_cast<std::uint64_t>(slot));
  std::vector<double> radii;
  std::vector<int> caps;
  for (const auto& u : sc.uavs) {
    radii.push_back(u.coverage_m);
    caps.push_back(u.capacity);
  }
  const Association assoc = greedy_association(coverage(positions, radii, sc.gts), caps, ch);
  return make_problem(sc.params, sc.uavs, positions, sc.gts, sc.eves, std::move(ch), assoc.served);
}

Precoders carry_over(const PrecodingProblem& now,
                     const std::vector<std::vector<int>>& served_before, const Precoders& before) {
  Precoders w = zero_precoders(now);
  for (std::size_t k = 0; k < w.size(); ++k) {
    if (k >= before.size() || k >= served_before.size() || now.served[k].empty() ||
        served_before[k].empty())
      continue;
    w[k].common = before[k].common;
    for (std::size_t j = 0; j < now.served[k].size(); ++j) {
      const auto it = std::find(served_before[k].begin(), served_before[k].end(), now.served[k][j]);
      if (it != served_before[k].end())
        w[k].priv[j] = before[k].priv[static_cast<std::size_t>(it - served_before[k].begin())];
    }
  }
  return w;
}

StepResult Environment::step(const std::vector<int>& action_indices) {
  if (!started_) throw std::logic_error("Environment::step before reset");
  if (done()) throw std::logic_error("Environment::step after the episode ended");
  const std::size_t K = scenario_.uavs.size();
  if (action_indices.size() != K)
    throw std::invalid_argument("step: " + std::to_string(action_indices.size()) +
                                " actions, expected one per UAV (" + std::to_string(K) + ")");
  StepResult r;
  r.slot = state_.slot;
  for (std::size_t k = 0; k < K; ++k) {
    try {
      r.actions.push_back(actions_.decode(action_indices[k]));
    } catch (const std::out_of_range& e) {
      throw std::invalid_argument("step: UAV " + std::to_string(k) + ": " + e.what());
    }
  }
  MoveResult mv = apply_moves(scenario_.params, state_.uav_positions, r.actions);
  r.positions = mv.positions;
  r.out_of_area = mv.out_of_area;
  r.collision = mv.collision;

  const PrecodingProblem problem = problem_at(r.positions, r.slot);
  Precoders warm;
  const bool have_warm = !last_precoders_.empty();
  if (have_warm) warm = carry_over(problem, last_served_, last_precoders_);
  r.precode = precoder_->precode(problem, have_warm ? &warm : nullptr);
  last_precoders_ = r.precode.precoders;
  last_served_ = problem.served;

  const auto& P = scenario_.params;
  const double w_sr = scenario_.w_sr(), w_ec = scenario_.w_ec();
  r.r_sr = r.precode.evaluation.sum_secrecy;
  r.objective = r.precode.evaluation.objective;
  r.served = r.precode.evaluation.served;
  double total_energy = 0.0;
  for (std::size_t k = 0; k < K; ++k) {
    r.energy_j.push_back(slot_energy(P.propulsion, r.actions[k].speed_mps, P.slot_s));
    total_energy += r.energy_j.back();
  }
  r.r_ec = -total_energy;
  double reward_sum = 0.0;
  for (std::size_t k = 0; k < K; ++k) {
    const double rk = w_sr * r.r_sr + w_ec * r.r_ec - P.p_loc * (r.out_of_area[k] ? 1.0 : 0.0) -
                      P.p_col * (r.collision[k] ? 1.0 : 0.0);
    r.rewards.push_back(rk);
    reward_sum += rk;
    totals_.collisions += r.collision[k] ? 1 : 0;
    totals_.out_of_area += r.out_of_area[k] ? 1 : 0;
  }
  totals_.cumulative_secrecy += r.r_sr;
  totals_.cumulative_objective += r.objective;
  totals_.energy_j += total_energy;
  totals_.reward += reward_sum / static_cast<double>(K);

  state_.uav_positions = r.positions;
  state_.previous_moves = action_indices;
  ++state_.slot;
  r.done = done();
  return r;
}

}  // namespace hetuav

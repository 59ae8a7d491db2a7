#include "hetuav/planning/expert.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "hetuav/model/energy.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/policy/safe_actions.hpp"

namespace hetuav {

void HeuristicExpertOptions::validate() const {
  auto nonneg = [](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("expert.") + name + " must be finite and >= 0");
  };
  nonneg(eve_weight, "eve_weight");
  nonneg(travel_weight, "travel_weight");
  nonneg(energy_weight, "energy_weight");
  nonneg(slack_fraction, "slack_fraction");
  nonneg(grid_m, "grid_m");
  nonneg(separation_m, "separation_m");
}

HeuristicExpert::HeuristicExpert(const Scenario& scenario, HeuristicExpertOptions options)
    : scenario_(scenario), options_(options), space_(scenario.params) {
  options_.validate();
  scenario_.validate();
  const auto& P = scenario_.params;
  const int K = static_cast<int>(scenario_.uavs.size());
  const double D = P.area_m;
  const double grid = options_.grid_m > 0.0 ? options_.grid_m : D / 40.0;
  const double separation =
      options_.separation_m > 0.0 ? options_.separation_m : 2.0 * P.collision_m;

  std::vector<Vec2> candidates;
  for (double x = 0.0; x <= D + 1e-9; x += grid)
    for (double y = 0.0; y <= D + 1e-9; y += grid) candidates.emplace_back(x, y);
  for (const auto& g : scenario_.gts) candidates.push_back(g.position);

  const std::vector<int> order = uavs_by_strength(scenario_);

  targets_.assign(static_cast<std::size_t>(K), Vec2::Zero());
  claims_.assign(static_cast<std::size_t>(K), {});
  std::vector<bool> claimed(scenario_.gts.size(), false);
  std::vector<Vec2> chosen;
  for (const int k : order) {
    const auto& u = scenario_.uavs[static_cast<std::size_t>(k)];
    const double r2 = u.coverage_m * u.coverage_m;
    double best = -std::numeric_limits<double>::infinity();
    Vec2 best_point = u.position;
    for (const auto& c : candidates) {
      bool too_close = false;
      for (const auto& t : chosen) too_close = too_close || (c - t).norm() < separation;
      if (too_close) continue;
      int gts = 0, eves = 0;
      for (std::size_t i = 0; i < scenario_.gts.size(); ++i)
        if (!claimed[i] && (scenario_.gts[i].position - c).squaredNorm() <= r2) ++gts;
      for (const auto& e : scenario_.eves)
        if ((e.position - c).squaredNorm() <= r2) ++eves;
      const double score = std::min(gts, u.capacity) - options_.eve_weight * eves -
                           options_.travel_weight * (c - u.position).norm() / D;
      if (score > best) {
        best = score;
        best_point = c;
      }
    }
    targets_[static_cast<std::size_t>(k)] = best_point;
    chosen.push_back(best_point);
    // Claim the nearest unclaimed GTs in coverage, up to the capacity.
    std::vector<std::pair<double, int>> near;
    for (std::size_t i = 0; i < scenario_.gts.size(); ++i) {
      const double d2 = (scenario_.gts[i].position - best_point).squaredNorm();
      if (!claimed[i] && d2 <= r2) near.emplace_back(d2, static_cast<int>(i));
    }
    std::sort(near.begin(), near.end());
    for (std::size_t j = 0; j < near.size() && static_cast<int>(j) < u.capacity; ++j) {
      claimed[static_cast<std::size_t>(near[j].second)] = true;
      claims_[static_cast<std::size_t>(k)].push_back(near[j].second);
    }
  }

  const double p_hover = propulsion_power(P.propulsion, 0.0);
  for (int a = 0; a < space_.size(); ++a)
    power_ratio_.push_back(propulsion_power(P.propulsion, space_.decode(a).speed_mps) / p_hover);
}

std::vector<int> HeuristicExpert::act(const std::vector<Vec2>& positions) const {
  const auto& P = scenario_.params;
  const std::size_t K = scenario_.uavs.size();
  if (positions.size() != K)
    throw std::invalid_argument("expert: " + std::to_string(positions.size()) + " positions for " +
                                std::to_string(K) + " UAVs");
  const double step_scale = P.v_max_mps * P.slot_s;
  // The moves are the safe ones (policy/safe_actions.hpp), the UAVs deciding in index order.
  const SafeActions safe = SafeActions::for_model(P);
  std::vector<char> mask;
  std::vector<Vec2> next = positions;  // decided UAVs hold their next position
  std::vector<int> out(K, space_.encode(0, Direction::kStill));
  for (std::size_t k = 0; k < K; ++k) {
    const double slack = options_.slack_fraction * scenario_.uavs[k].coverage_m;
    double best = std::numeric_limits<double>::infinity();
    int best_a = out[k];
    safe.admissible(next, k, mask);
    for (int a = 0; a < space_.size(); ++a) {
      if (!mask[static_cast<std::size_t>(a)]) continue;
      const Vec2 p = safe.target(positions[k], a);
      const double dist = std::max(0.0, (p - targets_[k]).norm() - slack);
      const double score =
          dist / step_scale + options_.energy_weight * power_ratio_[static_cast<std::size_t>(a)];
      if (score < best - 1e-12) {
        best = score;
        best_a = a;
      }
    }
    out[k] = best_a;
    next[k] = clip_to_area(P, move_target(P, positions[k], space_.decode(best_a)));
  }
  return out;
}

}  // namespace hetuav

#include "hetuav/policy/safe_actions.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "hetuav/policy/actions.hpp"

namespace hetuav {

SafeActions::SafeActions(double area_m, double collision_m, std::vector<double> speed_levels_mps,
                         double slot_s)
    : area_m_(area_m),
      collision_m_(collision_m),
      slot_s_(slot_s),
      speeds_(std::move(speed_levels_mps)) {
  if (!(area_m_ > 0.0 && std::isfinite(area_m_)))
    throw std::invalid_argument("safe actions: area_m must be finite and > 0");
  if (!(collision_m_ >= 0.0 && std::isfinite(collision_m_)))
    throw std::invalid_argument("safe actions: collision_m must be finite and >= 0");
  if (!(slot_s_ >= 0.0 && std::isfinite(slot_s_)))
    throw std::invalid_argument("safe actions: slot_s must be finite and >= 0");
  if (speeds_.empty()) throw std::invalid_argument("safe actions: no speed level");
}

SafeActions SafeActions::for_model(const ModelParams& P) {
  return SafeActions(P.area_m, P.collision_m, ActionSpace(P).speed_levels(), P.slot_s);
}

Vec2 SafeActions::target(const Vec2& p, int move) const {
  return p + slot_s_ * move_velocity(speeds_, move);
}

bool SafeActions::inside(const Vec2& t) const {
  return t.x() >= 0.0 && t.x() <= area_m_ && t.y() >= 0.0 && t.y() <= area_m_;
}

int SafeActions::admissible(const std::vector<Vec2>& next, std::size_t k,
                            std::vector<char>& mask) const {
  mask.assign(static_cast<std::size_t>(moves()), 0);
  int count = 0;
  for (int m = 0; m < moves(); ++m) {
    const Vec2 t = target(next[k], m);
    if (!inside(t)) continue;
    bool close = false;
    for (std::size_t j = 0; j < next.size() && !close; ++j)
      close = j != k && (t - next[j]).norm() < collision_m_;
    if (close) continue;
    mask[static_cast<std::size_t>(m)] = 1;
    ++count;
  }
  return count;
}

int SafeActions::fallback(const std::vector<Vec2>& next, std::size_t k) const {
  int best = static_cast<int>(Direction::kStill);
  double best_gap = -std::numeric_limits<double>::infinity();
  for (int m = 0; m < moves(); ++m) {
    const Vec2 t = target(next[k], m);
    if (!inside(t)) continue;
    double gap = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < next.size(); ++j)
      if (j != k) gap = std::min(gap, (t - next[j]).norm());
    if (gap > best_gap) {
      best_gap = gap;
      best = m;
    }
  }
  return best;
}

int SafeActions::choices(const std::vector<Vec2>& next, std::size_t k,
                         std::vector<char>& mask) const {
  const int n = admissible(next, k, mask);
  if (n == 0) mask[static_cast<std::size_t>(fallback(next, k))] = 1;
  return moves() - n;
}

}  // namespace hetuav

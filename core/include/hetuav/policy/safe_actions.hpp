// Safe actions: the moves a UAV may make in a slot. A move is admissible when its target (before
// any clipping) stays in the area [0, D]^2 and ends at least d_c from every other UAV, the UAVs
// taken in index order: those already decided at their next positions, the others where they
// are (the heuristic expert's collision rule). Every UAV deciding this way ends the slot inside
// the area and at least d_c from every other UAV; a swarm that starts that way can always hover.
#pragma once

#include <cstddef>
#include <vector>

#include "hetuav/model/scenario.hpp"

namespace hetuav {

class SafeActions {
 public:
  /// speed_levels_mps: the action encoding's speeds (move m = level * 5 + direction; the still
  /// direction and level 0 hover), slot_s: the slot length. Throws std::invalid_argument for a
  /// non-positive area, a negative d_c or slot, or no speed level.
  SafeActions(double area_m, double collision_m, std::vector<double> speed_levels_mps,
              double slot_s = 1.0);
  /// The rule of a model: its area, d_c, slot and the action space's speed levels.
  static SafeActions for_model(const ModelParams& params);

  int moves() const { return static_cast<int>(speeds_.size()) * 5; }
  /// Where move m takes a UAV at p in one slot (not clipped).
  Vec2 target(const Vec2& p, int move) const;
  /// Marks UAV k's admissible moves in mask (resized to moves()) given `next`: the next positions
  /// of the UAVs decided before k and the current positions of the others (next[k] is k's
  /// current position). Returns how many are admissible.
  int admissible(const std::vector<Vec2>& next, std::size_t k, std::vector<char>& mask) const;
  /// When no move is admissible (the swarm started closer than d_c, or outside the area): the
  /// in-area move farthest from the nearest other UAV (hover when none is in the area).
  int fallback(const std::vector<Vec2>& next, std::size_t k) const;
  /// The moves UAV k may choose (what a policy picks among): its admissible ones, or the
  /// fallback alone when none is. Returns how many moves the rule excluded.
  int choices(const std::vector<Vec2>& next, std::size_t k, std::vector<char>& mask) const;

 private:
  bool inside(const Vec2& t) const;

  double area_m_, collision_m_, slot_s_;
  std::vector<double> speeds_;
};

}  // namespace hetuav

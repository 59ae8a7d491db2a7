// The discrete action encoding (docs/model.md section 10), kept in one place.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "hetuav/model/params.hpp"
#include "hetuav/model/scenario.hpp"

namespace hetuav {

enum class Direction : int { kPlusY = 0, kMinusY = 1, kMinusX = 2, kPlusX = 3, kStill = 4 };
constexpr int kDirections = 5;
/// Names as published by the API: "+y", "-y", "-x", "+x", "still".
std::string_view direction_name(Direction d);
/// Unit step of a direction ((0, 0) for still).
Vec2 direction_vector(Direction d);

struct Action {
  int index = 0;
  int speed_level = 0;
  Direction direction = Direction::kStill;
  double speed_mps = 0.0;  ///< commanded speed; 0 when the level is 0 or the direction is still
  bool hover() const { return speed_mps == 0.0; }
};

/// The commanded speed of move m = speed_level * 5 + direction under an encoding's speed levels
/// (0 for the still direction): ActionSpace::decode's for its own levels, and the same rule for a
/// policy's or the safe-action rule's list. Throws std::out_of_range for a level outside it.
double move_speed(const std::vector<double>& speed_levels_mps, int move);
/// That move's velocity (m/s): move_speed along its direction.
Vec2 move_velocity(const std::vector<double>& speed_levels_mps, int move);

/// Action index = speed_level * 5 + direction.
class ActionSpace {
 public:
  explicit ActionSpace(const ModelParams& params);
  int size() const { return static_cast<int>(speeds_.size()) * kDirections; }
  /// {0} U { vmin (vmax/vmin)^(l/(|L|-2)) : l = 0..|L|-2 }.
  const std::vector<double>& speed_levels() const { return speeds_; }
  /// Throws std::out_of_range for an index outside [0, size()).
  Action decode(int index) const;
  int encode(int speed_level, Direction d) const;

 private:
  std::vector<double> speeds_;
};

}  // namespace hetuav

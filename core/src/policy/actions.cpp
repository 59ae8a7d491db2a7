#include "hetuav/policy/actions.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace hetuav {

std::string_view direction_name(Direction d) {
  switch (d) {
    case Direction::kPlusY:
      return "+y";
    case Direction::kMinusY:
      return "-y";
    case Direction::kMinusX:
      return "-x";
    case Direction::kPlusX:
      return "+x";
    case Direction::kStill:
      return "still";
  }
  return "still";
}

Vec2 direction_vector(Direction d) {
  switch (d) {
    case Direction::kPlusY:
      return {0.0, 1.0};
    case Direction::kMinusY:
      return {0.0, -1.0};
    case Direction::kMinusX:
      return {-1.0, 0.0};
    case Direction::kPlusX:
      return {1.0, 0.0};
    case Direction::kStill:
      return {0.0, 0.0};
  }
  return {0.0, 0.0};
}

double move_speed(const std::vector<double>& speed_levels_mps, int move) {
  if (move < 0) throw std::out_of_range("move " + std::to_string(move) + " is negative");
  const auto dir = static_cast<Direction>(move % kDirections);
  return dir == Direction::kStill
             ? 0.0
             : speed_levels_mps.at(static_cast<std::size_t>(move / kDirections));
}

Vec2 move_velocity(const std::vector<double>& speed_levels_mps, int move) {
  return direction_vector(static_cast<Direction>(move % kDirections)) *
         move_speed(speed_levels_mps, move);
}

ActionSpace::ActionSpace(const ModelParams& params) {
  if (params.speed_levels < 2) throw std::invalid_argument("speed_levels must be >= 2");
  speeds_.push_back(0.0);
  const int L = params.speed_levels;
  for (int l = 0; l <= L - 2; ++l) {
    const double frac = L == 2 ? 0.0 : static_cast<double>(l) / (L - 2);
    speeds_.push_back(params.v_min_mps * std::pow(params.v_max_mps / params.v_min_mps, frac));
  }
}

Action ActionSpace::decode(int index) const {
  if (index < 0 || index >= size())
    throw std::out_of_range("action " + std::to_string(index) + " outside [0, " +
                            std::to_string(size()) + ")");
  Action a;
  a.index = index;
  a.speed_level = index / kDirections;
  a.direction = static_cast<Direction>(index % kDirections);
  a.speed_mps = move_speed(speeds_, index);
  return a;
}

int ActionSpace::encode(int speed_level, Direction d) const {
  if (speed_level < 0 || speed_level >= static_cast<int>(speeds_.size()))
    throw std::out_of_range("speed level out of range");
  return speed_level * kDirections + static_cast<int>(d);
}

}  // namespace hetuav

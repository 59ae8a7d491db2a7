// Movement rules that need no trained policy: hover and seeded random actions.
#pragma once

#include <cstdint>
#include <vector>

#include "hetuav/policy/actions.hpp"

namespace hetuav {

/// Every UAV hovers (speed level 0, direction still).
std::vector<int> hover_actions(const ActionSpace& space, int uavs);
/// Uniform random actions from a stream keyed by (seed, slot, uav): reproducible per slot.
std::vector<int> random_actions(const ActionSpace& space, int uavs, std::uint64_t seed, int slot);

}  // namespace hetuav

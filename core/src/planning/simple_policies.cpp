#include "hetuav/planning/simple_policies.hpp"

#include "hetuav/model/random.hpp"

namespace hetuav {

std::vector<int> hover_actions(const ActionSpace& space, int uavs) {
  return std::vector<int>(static_cast<std::size_t>(uavs), space.encode(0, Direction::kStill));
}

std::vector<int> random_actions(const ActionSpace& space, int uavs, std::uint64_t seed, int slot) {
  constexpr std::uint64_t kRandomPolicyStream = 0x52414e44;  // "RAND"
  std::vector<int> out;
  for (int k = 0; k < uavs; ++k) {
    Rng rng = Rng::keyed({kRandomPolicyStream, seed, static_cast<std::uint64_t>(slot),
                          static_cast<std::uint64_t>(k)});
    out.push_back(static_cast<int>(rng.uniform_int(0, space.size() - 1)));
  }
  return out;
}

}  // namespace hetuav

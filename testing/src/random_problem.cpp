#include "hetuav/testing/random_problem.hpp"

#include <cmath>
#include <numbers>

#include "hetuav/model/channel.hpp"
#include "hetuav/model/random.hpp"

namespace hetuav {

PrecodingProblem random_precoding_problem(std::uint64_t seed) {
  Rng rng(seed);
  ModelParams mp;
  mp.antennas = rng.uniform() < 0.5 ? 2 : 4;
  const int K = static_cast<int>(rng.uniform_int(1, 4));
  std::vector<Uav> uavs;
  std::vector<Vec2> pos;
  std::vector<GroundNode> gts, eves;
  std::vector<std::vector<int>> served(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const double x = rng.uniform(100, 300), y = rng.uniform(100, 300);
    pos.emplace_back(x, y);
    const int n = static_cast<int>(rng.uniform_int(1, 7));
    uavs.push_back({pos.back(), 80.0, n, {}});
    for (int i = 0; i < n; ++i) {  // GTs inside this UAV's coverage
      const double r = rng.uniform(0, 75), a = rng.uniform(0, 2.0 * std::numbers::pi);
      served[static_cast<std::size_t>(k)].push_back(static_cast<int>(gts.size()));
      gts.push_back({pos.back() + r * Vec2(std::cos(a), std::sin(a))});
    }
  }
  const int E = static_cast<int>(rng.uniform_int(0, 5));
  for (int e = 0; e < E; ++e) {
    const double x = rng.uniform(50, 350), y = rng.uniform(50, 350);
    eves.push_back({{x, y}});
  }
  auto ch = generate_channels(mp, pos, gts, eves, seed, 0);
  // A GT may also sit in another UAV's coverage; it stays with the UAV it was placed for.
  return make_problem(mp, uavs, pos, gts, eves, std::move(ch), served);
}

}  // namespace hetuav

// Random precoding problems for tests and benchmarks: the population (1-4 UAVs, each
// with 1-7 GTs inside its 75 m coverage, 0-5 Eves anywhere in a 300 m square, M = 2 or 4,
// model channels). Deterministic in the seed.
#pragma once

#include <cstdint>

#include "hetuav/model/rates.hpp"

namespace hetuav {

PrecodingProblem random_precoding_problem(std::uint64_t seed);

}  // namespace hetuav

// S2DC against the direct NLP and the matched filter on the random population
// (random_precoding_problem(7000 + t), t = 0..count-1): the counts of instances where S2DC is at
// least as good, the F ratios and the solve times. The bench (`hetuav-bench --population N`)
// and the unit test share it.
#pragma once

#include <functional>

#include "hetuav/precoding/precoder.hpp"
#include "hetuav/precoding/s2dc.hpp"

namespace hetuav {

/// "At least as good": F_s2dc >= F_other - kPopulationTolerance * max(1, F_other).
inline constexpr double kPopulationTolerance = 1e-6;
inline bool at_least_as_good(double f, double other) {
  return f >= other - kPopulationTolerance * (other > 1.0 ? other : 1.0);
}

struct PopulationInstance {
  int index = 0;  ///< t (seed 7000 + t)
  const PrecodingProblem* problem = nullptr;
  PrecodeReport s2dc, direct, mrt;
  S2dcDiagnostics diagnostics;  ///< of the S2DC call
  bool s2dc_ge_mrt = false, s2dc_ge_direct = false;
};

struct PopulationSummary {
  int count = 0;
  int s2dc_ge_mrt = 0, s2dc_ge_direct = 0;
  double mean_ratio_mrt = 0.0;     ///< mean of F_s2dc / F_mrt (1 where F_mrt is 0)
  double mean_ratio_direct = 0.0;  ///< mean of F_s2dc / F_direct (1 where F_direct is 0)
  double worst_ratio_direct = 0.0;
  double median_ms_s2dc = 0.0, median_ms_direct = 0.0;
};

/// Runs the three precoders (S2DC with `options`, the direct NLP and the matched filter with
/// their defaults) on `count` >= 1 instances; `on_instance`, when set, sees each one as it ends.
/// `first`: the index of the first instance (instances first .. first + count - 1).
PopulationSummary compare_on_population(
    int count, const S2dcOptions& options,
    const std::function<void(const PopulationInstance&)>& on_instance = {}, int first = 0);

}  // namespace hetuav

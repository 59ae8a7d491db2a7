#include "hetuav/testing/population.hpp"

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "hetuav/precoding/baselines.hpp"
#include "hetuav/testing/random_problem.hpp"

namespace hetuav {
namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

double ratio(double f, double other) { return other > 1e-9 ? f / other : 1.0; }

}  // namespace

PopulationSummary compare_on_population(
    int count, const S2dcOptions& options,
    const std::function<void(const PopulationInstance&)>& on_instance, int first) {
  if (count < 1) throw std::invalid_argument("population count must be >= 1");
  if (first < 0) throw std::invalid_argument("population first instance must be >= 0");
  S2dcPrecoder s2dc(options);
  DirectPrecoder direct;
  MrtPrecoder mrt;
  PopulationSummary sum;
  sum.count = count;
  sum.worst_ratio_direct = 1e300;
  std::vector<double> ms_s2dc, ms_direct;
  for (int t = first; t < first + count; ++t) {
    const PrecodingProblem p = random_precoding_problem(7000 + static_cast<std::uint64_t>(t));
    PopulationInstance in;
    in.index = t;
    in.problem = &p;
    in.s2dc = s2dc.precode(p, nullptr, &in.diagnostics);
    in.direct = direct.precode(p, nullptr);
    in.mrt = mrt.precode(p, nullptr);
    const double fs = in.s2dc.evaluation.objective, fd = in.direct.evaluation.objective;
    const double fm = in.mrt.evaluation.objective;
    in.s2dc_ge_mrt = at_least_as_good(fs, fm);
    in.s2dc_ge_direct = at_least_as_good(fs, fd);
    sum.s2dc_ge_mrt += in.s2dc_ge_mrt;
    sum.s2dc_ge_direct += in.s2dc_ge_direct;
    sum.mean_ratio_mrt += ratio(fs, fm) / count;
    sum.mean_ratio_direct += ratio(fs, fd) / count;
    sum.worst_ratio_direct = std::min(sum.worst_ratio_direct, ratio(fs, fd));
    ms_s2dc.push_back(in.s2dc.solve_ms);
    ms_direct.push_back(in.direct.solve_ms);
    if (on_instance) on_instance(in);
  }
  sum.median_ms_s2dc = median(ms_s2dc);
  sum.median_ms_direct = median(ms_direct);
  return sum;
}

}  // namespace hetuav

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "hetuav/precoding/precoder.hpp"

namespace hetuav {

std::string_view to_string(PrecodeStatus s) {
  switch (s) {
    case PrecodeStatus::kConverged:
      return "converged";
    case PrecodeStatus::kMaxIterations:
      return "max_iterations";
    case PrecodeStatus::kDeadline:
      return "deadline";
    case PrecodeStatus::kNoServedGts:
      return "no_served_gts";
  }
  return "converged";
}

void MrtOptions::validate() const {
  if (!(common_fraction >= 0.0 && common_fraction < 1.0))
    throw std::invalid_argument("mrt common_fraction must be in [0, 1)");
}

MrtPrecoder::MrtPrecoder(MrtOptions options) : options_(options) { options_.validate(); }

namespace {
CVec unit(const CVec& h) {
  const double n = h.norm();
  return n > 0.0 ? CVec(h / n) : CVec(CVec::Zero(h.size()));
}
}  // namespace

Precoders MrtPrecoder::beams(const PrecodingProblem& problem, double common_fraction) {
  Precoders out = zero_precoders(problem);
  for (std::size_t k = 0; k < out.size(); ++k) {
    const auto& served = problem.served[k];
    if (served.empty()) continue;
    const double P = problem.max_power_w[k];
    const double n = static_cast<double>(served.size());
    CVec sum = CVec::Zero(problem.antennas);
    for (std::size_t j = 0; j < served.size(); ++j) {
      const CVec u = unit(problem.channels.gt[k][static_cast<std::size_t>(served[j])]);
      sum += u;
      out[k].priv[j] = std::sqrt((1.0 - common_fraction) * P / n) * u;
    }
    if (common_fraction > 0.0) {
      CVec dir = unit(sum);
      if (dir.squaredNorm() == 0.0)
        dir = unit(problem.channels.gt[k][static_cast<std::size_t>(served[0])]);
      out[k].common = std::sqrt(common_fraction * P) * dir;
    }
  }
  return out;
}

PrecodeReport MrtPrecoder::precode(const PrecodingProblem& problem, const Precoders* warm_start) {
  const auto t0 = std::chrono::steady_clock::now();
  problem.validate();
  if (warm_start) check_shapes(problem, *warm_start);  // accepted for interface parity, unused
  PrecodeReport r;
  r.method = "mrt";
  r.precoders = beams(problem, options_.common_fraction);
  r.evaluation = evaluate(problem, r.precoders);
  r.status = problem.served_count() == 0 ? PrecodeStatus::kNoServedGts : PrecodeStatus::kConverged;
  r.message = r.status == PrecodeStatus::kNoServedGts ? "no UAV serves a GT" : "closed form";
  r.trace = {r.evaluation.objective};
  r.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace hetuav

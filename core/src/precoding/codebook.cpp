#include "hetuav/precoding/codebook.hpp"

#include <chrono>
#include <cstdio>
#include <stdexcept>

#include "hetuav/precoding/baselines.hpp"
#include "precoding/precoding_common.hpp"

namespace hetuav {

std::string codebook_entry_name(int entry) {
  if (entry < 0 || entry >= kCodebookSize)
    throw std::invalid_argument("codebook entry " + std::to_string(entry) + " outside [0, " +
                                std::to_string(kCodebookSize) + ")");
  const double share = kCodebookCommonShares[static_cast<std::size_t>(entry % 3)];
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s/%.1f", entry / 3 == 0 ? "mrt" : "zf", share);
  return buf;
}

void CodebookPrecoder::set_choices(std::vector<int> choices) {
  for (const int c : choices) codebook_entry_name(c);  // validates
  choices_ = std::move(choices);
}

PrecodeReport CodebookPrecoder::precode(const PrecodingProblem& problem,
                                        const Precoders* warm_start) {
  const auto t0 = std::chrono::steady_clock::now();
  problem.validate();
  if (warm_start) check_shapes(problem, *warm_start);  // accepted for interface parity, unused
  PrecodeReport r;
  r.method = "codebook";
  if (problem.served_count() == 0) {
    r = detail::no_served_report(problem, r.method);
  } else {
    // Each family and share once for the whole swarm, then every UAV takes its entry's beams.
    std::array<Precoders, kCodebookSize> sets;
    std::array<bool, kCodebookSize> built{};
    r.precoders = zero_precoders(problem);
    for (std::size_t k = 0; k < r.precoders.size(); ++k) {
      const int c = k < choices_.size() ? choices_[k] : 0;
      auto& set = sets[static_cast<std::size_t>(c)];
      if (!built[static_cast<std::size_t>(c)]) {
        const double share = kCodebookCommonShares[static_cast<std::size_t>(c % 3)];
        set = c / 3 == 0 ? MrtPrecoder::beams(problem, share)
                         : ZfPrecoder::beams(problem, nullptr, share);
        built[static_cast<std::size_t>(c)] = true;
      }
      r.precoders[k] = set[k];
    }
    r.evaluation = evaluate(problem, r.precoders);
    detail::repair_common(problem, r.precoders, r.evaluation);
    r.status = PrecodeStatus::kConverged;
    r.message = "codebook";
    r.trace = {r.evaluation.objective};
  }
  r.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace hetuav

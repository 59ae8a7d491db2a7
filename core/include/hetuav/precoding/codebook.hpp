// The discrete precoding codebook of the coupled ISAC/MASAC baselines: the agent picks
// its UAV's precoding per slot instead of S2DC solving it.
//
// Entry c of the codebook (kCodebookSize = 6): beam family c / 3 (0: matched filter toward each
// served GT, 1: null-steering toward the UAV's Eves where M allows, else matched filter) and
// common-stream share {0, 0.3, 0.6}[c % 3] of the UAV's budget (the common beam as in
// MrtPrecoder::beams / ZfPrecoder::beams). Private streams split the rest equally. A common
// stream that breaks the common-secrecy constraint Rc_i >= Rc_e is scaled down until it holds
// (the same repair S2DC's starts get), so every codebook answer is feasible.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "hetuav/precoding/precoder.hpp"

namespace hetuav {

inline constexpr int kCodebookSize = 6;
inline constexpr std::array<double, 3> kCodebookCommonShares = {0.0, 0.3, 0.6};
/// "mrt/0.0", "mrt/0.3", ..., "zf/0.6".
std::string codebook_entry_name(int entry);

/// Precodes with one codebook entry per UAV, set before each call (set_choices); UAVs without
/// a choice use entry 0. Closed form: no solver.
class CodebookPrecoder final : public Precoder {
 public:
  std::string_view name() const override { return "codebook"; }
  /// Throws std::invalid_argument for an entry outside [0, kCodebookSize).
  void set_choices(std::vector<int> choices);
  const std::vector<int>& choices() const { return choices_; }
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) override;

 private:
  std::vector<int> choices_;
};

}  // namespace hetuav

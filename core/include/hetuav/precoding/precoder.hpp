// The pluggable precoder interface. Every precoder (S2DC, baselines) returns a report whose
// rates and objective come from the core evaluator.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hetuav/model/rates.hpp"

namespace hetuav {

/// Why a precoder stopped. Each value is produced by exactly one condition:
enum class PrecodeStatus {
  kConverged,      ///< the method finished normally (closed form, or relative change <= tol)
  kMaxIterations,  ///< an iterative method used its iteration budget
  kDeadline,       ///< the deadline passed; the best feasible iterate so far is returned
  kNoServedGts,    ///< no UAV serves a GT: nothing to optimise, every UAV silent, all rates 0
};
std::string_view to_string(PrecodeStatus s);

struct PrecodeReport {
  PrecodeStatus status = PrecodeStatus::kConverged;
  std::string method;
  std::string message;
  Precoders precoders;
  Evaluation evaluation;  ///< the evaluator's verdict on `precoders`
  int iterations = 0;
  std::vector<double> trace;       ///< objective F after each iteration
  double rank_one_residual = 0.0;  ///< max (tr W - lambda_max) / tr W (0 for vector methods)
  double solve_ms = 0.0;
};

class Precoder {
 public:
  virtual ~Precoder() = default;
  virtual std::string_view name() const = 0;
  /// Computes precoders for `problem`; `warm_start` (may be null) has the problem's shapes.
  /// Throws std::invalid_argument when the problem or the warm start is malformed.
  virtual PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) = 0;
};

/// Matched-filter (MRT) precoding, closed form.
struct MrtOptions {
  /// Share of each UAV's budget on the common stream (beam: matched to the sum of the served
  /// GTs' unit channel directions). 0 disables the common stream. Default 0: private streams
  /// only, budget split equally, each matched to its GT.
  double common_fraction = 0.0;
  void validate() const;
};

class MrtPrecoder final : public Precoder {
 public:
  explicit MrtPrecoder(MrtOptions options = {});
  std::string_view name() const override { return "mrt"; }
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) override;
  /// The matched-filter precoders alone (no evaluation), for use as a start by other methods.
  static Precoders beams(const PrecodingProblem& problem, double common_fraction);

 private:
  MrtOptions options_;
};

}  // namespace hetuav

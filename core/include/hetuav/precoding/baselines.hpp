// Baseline precoders behind the same interface as S2DC, evaluated by the same evaluator:
// null-steering toward the UAV's Eves (`zf`) and a direct local NLP over the precoding vectors
// (`direct`). The matched filter (`mrt`) lives in precoder.hpp.
#pragma once

#include <memory>
#include <optional>
#include <string_view>

#include "hetuav/precoding/precoder.hpp"

namespace hetuav {

/// Null-steering: each private beam is the served GT's channel projected onto the orthogonal
/// complement of the UAV's Eves' channels (needs M > |E_k|; otherwise, or when the projection
/// vanishes, the matched filter). No common stream; the budget is split equally.
class ZfPrecoder final : public Precoder {
 public:
  std::string_view name() const override { return "zf"; }
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) override;
  /// With common_fraction > 0 a common stream (that share of the budget) is added, steered along
  /// the sum of the served GTs' channel directions projected off the Eves (a start for S2DC).
  static Precoders beams(const PrecodingProblem& problem, int* fallbacks = nullptr,
                         double common_fraction = 0.0);
};

struct DirectOptions {
  int max_iterations = 500;  ///< Ipopt iterations per start
  double tolerance = 1e-7;   ///< Ipopt tol
  std::optional<double> deadline_ms;
  double mrt_common_fraction = 0.3;  ///< common share of the matched-filter start
  /// Threads the starts are spread over, the caller included (1: serial; same answer).
  int threads = 2;
  /// With M = 2, each UAV's total covariance sum_s w w^H as M^2 variables tied by quadratic
  /// equalities, held by the rows its streams enter together (the same NLP, a sparser KKT
  /// system; see S2dcOptions::total_covariance_blocks).
  bool total_covariances = true;
  void validate() const;
};

/// Direct local NLP: maximise the epigraph of min_i S_i over the precoding vectors themselves
/// (exact rates: each log argument gets a slack bounded in the direction that makes the model
/// a relaxation-free reformulation; the common-secrecy constraint is enforced), solved by Ipopt
/// from the standard starts (warm, SLNR, matched filter with and without a common stream); the
/// best F is kept.
class DirectPrecoder final : public Precoder {
 public:
  explicit DirectPrecoder(DirectOptions options = {});
  std::string_view name() const override { return "direct"; }
  PrecodeReport precode(const PrecodingProblem& problem, const Precoders* warm_start) override;

 private:
  DirectOptions options_;
};

/// Options shared by every method of the API (`options` of /v1/precode).
struct MethodOptions {
  int max_iterations = 30;
  double tolerance = 1e-4;
  std::optional<double> deadline_ms;
  /// s2dc, direct: threads one call spreads its starts over, the caller's included.
  int threads = 2;
};
/// The precoder of a method name (s2dc, mrt, zf, direct); throws std::invalid_argument on an
/// unknown name. For `direct`, max_iterations counts Ipopt iterations (x20 of the DC budget).
std::unique_ptr<Precoder> make_precoder(std::string_view method, const MethodOptions& options);
/// True for the names make_precoder knows.
bool is_precoder_method(std::string_view method);

}  // namespace hetuav

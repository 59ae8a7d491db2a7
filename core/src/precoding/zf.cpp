#include <Eigen/Dense>
#include <chrono>
#include <cmath>

#include "hetuav/precoding/baselines.hpp"

namespace hetuav {

Precoders ZfPrecoder::beams(const PrecodingProblem& problem, int* fallbacks,
                            double common_fraction) {
  Precoders out = zero_precoders(problem);
  const int M = problem.antennas;
  int fb = 0;
  for (std::size_t k = 0; k < out.size(); ++k) {
    const auto& served = problem.served[k];
    if (served.empty()) continue;
    const std::vector<int> eves = problem.eves_of(static_cast<int>(k));
    Eigen::MatrixXcd P = Eigen::MatrixXcd::Identity(M, M);
    const bool can_null = !eves.empty() && static_cast<int>(eves.size()) < M;
    if (can_null) {
      Eigen::MatrixXcd G(M, static_cast<Eigen::Index>(eves.size()));
      for (std::size_t e = 0; e < eves.size(); ++e)
        G.col(static_cast<Eigen::Index>(e)) =
            problem.channels.eve[k][static_cast<std::size_t>(eves[e])];
      // Orthonormal basis of the Eves' span (rank-revealing QR), then P = I - Q Q^H.
      Eigen::ColPivHouseholderQR<Eigen::MatrixXcd> qr(G);
      const Eigen::Index r = qr.rank();
      const Eigen::MatrixXcd Q = qr.householderQ() * Eigen::MatrixXcd::Identity(M, r);
      P -= Q * Q.adjoint();
    } else if (!eves.empty()) {
      ++fb;
    }
    const double p = std::sqrt((1.0 - common_fraction) * problem.max_power_w[k] /
                               static_cast<double>(served.size()));
    CVec sum = CVec::Zero(M);
    for (std::size_t j = 0; j < served.size(); ++j) {
      const CVec& h = problem.channels.gt[k][static_cast<std::size_t>(served[j])];
      if (h.norm() > 0.0) sum += h / h.norm();
    }
    if (common_fraction > 0.0) {
      CVec c = P * sum;
      if (c.norm() <= 1e-9 * std::max(1.0, sum.norm())) c = sum;
      if (c.norm() > 0.0)
        out[k].common = std::sqrt(common_fraction * problem.max_power_w[k]) * c / c.norm();
    }
    for (std::size_t j = 0; j < served.size(); ++j) {
      const CVec& h = problem.channels.gt[k][static_cast<std::size_t>(served[j])];
      CVec v = P * h;
      if (v.norm() <= 1e-9 * h.norm()) {  // the GT lies in the Eves' span: matched filter
        v = h;
        if (can_null) ++fb;
      }
      const double n = v.norm();
      if (n > 0.0) out[k].priv[j] = (p / n) * v;
    }
  }
  if (fallbacks) *fallbacks = fb;
  return out;
}

PrecodeReport ZfPrecoder::precode(const PrecodingProblem& problem, const Precoders* warm_start) {
  const auto t0 = std::chrono::steady_clock::now();
  problem.validate();
  if (warm_start) check_shapes(problem, *warm_start);
  PrecodeReport r;
  r.method = "zf";
  int fallbacks = 0;
  r.precoders = beams(problem, &fallbacks);
  r.evaluation = evaluate(problem, r.precoders);
  r.status = problem.served_count() == 0 ? PrecodeStatus::kNoServedGts : PrecodeStatus::kConverged;
  r.message = r.status == PrecodeStatus::kNoServedGts
                  ? "no UAV serves a GT"
                  : "closed form; " + std::to_string(fallbacks) +
                        " beam(s) fell back to the matched filter (too many Eves for M)";
  r.trace = {r.evaluation.objective};
  r.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace hetuav

#include "hetuav/planning/sca_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "hetuav/model/association.hpp"
#include "hetuav/model/channel.hpp"
#include "hetuav/model/energy.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/policy/observation.hpp"
#include "hetuav/policy/safe_actions.hpp"
#include "nlp/nlp.hpp"

namespace hetuav {
namespace {

constexpr double kDistEps2 = 1e-6;  // m^2: smooths |q - x| at q = x
constexpr double kDiffStep = 1e-2;  // m (or m/s): central differences of 1-D model curves

struct UavTerms {
  Vec2 p;                 // current position
  std::vector<Vec2> gts;  // S_k positions
  double rho = 0.0;       // Pmax M / (|S_k| sigma^2)
  double coverage = 1.0;
};

class Surrogate {
 public:
  Surrogate(const Scenario& sc, const ScaPlannerOptions& o) : sc_(sc), o_(o) {
    w_sr_ = sc.w_sr();
    w_ec_ = sc.w_ec() * o.energy_weight_scale;
  }

  double rate(double rho, double d) const {
    return std::log2(1.0 + rho * path_gain(sc_.params.channel, sc_.params.altitude_m, d));
  }
  double rate_slope(double rho, double d) const {
    const double h = std::min(kDiffStep, 0.5 * d + 1e-9);
    return (rate(rho, d + h) - rate(rho, std::max(0.0, d - h))) / (d + h - std::max(0.0, d - h));
  }
  double energy(const Vec2& q, const Vec2& p) const {
    const double dt = sc_.params.slot_s;
    const double v = std::sqrt((q - p).squaredNorm() + kDistEps2) / dt;
    return w_ec_ * dt * propulsion_power(sc_.params.propulsion, v);
  }
  Vec2 energy_grad(const Vec2& q, const Vec2& p) const {
    const double dt = sc_.params.slot_s;
    const double s = std::sqrt((q - p).squaredNorm() + kDistEps2);
    const double v = s / dt;
    const double h = std::min(kDiffStep, 0.5 * v);
    const double dP = (propulsion_power(sc_.params.propulsion, v + h) -
                       propulsion_power(sc_.params.propulsion, v - h)) /
                      (2.0 * h);
    return w_ec_ * dt * dP * (q - p) / (s * dt);
  }
  static double dist(const Vec2& a, const Vec2& b) {
    return std::sqrt((a - b).squaredNorm() + kDistEps2);
  }
  const Vec2* nearest_eve(const Vec2& q) const {
    const Vec2* best = nullptr;
    double bd = std::numeric_limits<double>::infinity();
    for (const auto& e : sc_.eves) {
      const double d = (e.position - q).squaredNorm();
      if (d < bd) bd = d, best = &e.position;
    }
    return best;
  }
  double hinge(const UavTerms& t, const Vec2& q) const {
    double h = 0.0;
    for (const auto& g : t.gts) {
      const double over = std::max(0.0, dist(q, g) - t.coverage);
      h += over * over;
    }
    return o_.coverage_weight * h / (t.coverage * t.coverage);
  }
  // The smooth part (rates - energy) of S_k and its gradient, Eve fixed to `eve`.
  double smooth(const UavTerms& t, const Vec2& q, const Vec2* eve, Vec2* grad) const {
    double f = 0.0;
    Vec2 gsum = Vec2::Zero();
    const double leak = eve ? rate(t.rho, dist(q, *eve)) : 0.0;
    for (const auto& g : t.gts) {
      const double d = dist(q, g);
      f += w_sr_ * (rate(t.rho, d) - leak);
      if (grad) gsum += w_sr_ * rate_slope(t.rho, d) * (q - g) / d;
    }
    if (eve && grad) {
      const double d = dist(q, *eve);
      gsum -= w_sr_ * static_cast<double>(t.gts.size()) * rate_slope(t.rho, d) * (q - *eve) / d;
    }
    f -= energy(q, t.p);
    if (grad) *grad = gsum - energy_grad(q, t.p);
    return f;
  }
  // The true S_k (leakage from the nearest Eve at q).
  double value(const UavTerms& t, const Vec2& q) const {
    return smooth(t, q, nearest_eve(q), nullptr) - hinge(t, q);
  }
  const Scenario& scenario() const { return sc_; }
  const ScaPlannerOptions& options() const { return o_; }

 private:
  const Scenario& sc_;
  const ScaPlannerOptions& o_;
  double w_sr_ = 0.0, w_ec_ = 0.0;
};

// One convex step: minimise sum_k -G_k.(q_k - q0_k) + L/2 |q_k - q0_k|^2 + hinge_k(q_k)
// subject to the speed discs, the area box and the tangent collision restrictions.
class ScaStep final : public nlp::SmoothNlp {
 public:
  ScaStep(const Surrogate& s, const std::vector<UavTerms>& terms, const std::vector<Vec2>& q0,
          const std::vector<Vec2>& grad, double L)
      : s_(s), terms_(terms), q0_(q0), grad_(grad), L_(L) {
    const auto& P = s.scenario().params;
    const double reach = 2.0 * P.v_max_mps * P.slot_s + P.collision_m;
    const int K = static_cast<int>(q0.size());
    for (int j = 0; j < K; ++j)
      for (int k = j + 1; k < K; ++k)
        if ((q0[static_cast<std::size_t>(k)] - q0[static_cast<std::size_t>(j)]).norm() < reach)
          pairs_.emplace_back(j, k);
  }
  int n() const override { return 2 * static_cast<int>(q0_.size()); }
  int m() const override { return static_cast<int>(q0_.size() + pairs_.size()); }
  void bounds(double* xl, double* xu, double* gl, double* gu) const override {
    const auto& P = s_.scenario().params;
    for (int i = 0; i < n(); ++i) xl[i] = 0.0, xu[i] = P.area_m;
    const double r = P.v_max_mps * P.slot_s;
    const std::size_t K = q0_.size();
    for (std::size_t k = 0; k < K; ++k) gl[k] = -nlp::kInf, gu[k] = r * r;
    for (std::size_t c = 0; c < pairs_.size(); ++c) {
      const auto [j, k] = pairs_[c];
      gl[K + c] = P.collision_m * P.collision_m + (q0_[k] - q0_[j]).squaredNorm();
      gu[K + c] = nlp::kInf;
    }
  }
  void start(double* x) const override {
    for (std::size_t k = 0; k < q0_.size(); ++k) x[2 * k] = q0_[k].x(), x[2 * k + 1] = q0_[k].y();
  }
  static Vec2 at(const double* x, std::size_t k) { return {x[2 * k], x[2 * k + 1]}; }
  double f(const double* x) override {
    double v = 0.0;
    for (std::size_t k = 0; k < q0_.size(); ++k) {
      const Vec2 d = at(x, k) - q0_[k];
      v += -grad_[k].dot(d) + 0.5 * L_ * d.squaredNorm() + s_.hinge(terms_[k], at(x, k));
    }
    return v;
  }
  void grad_f(const double* x, double* g) override {
    for (std::size_t k = 0; k < q0_.size(); ++k) {
      const Vec2 q = at(x, k);
      Vec2 gk = -grad_[k] + L_ * (q - q0_[k]);
      const auto& t = terms_[k];
      const double w = 2.0 * s_.options().coverage_weight / (t.coverage * t.coverage);
      for (const auto& gt : t.gts) {
        const double d = Surrogate::dist(q, gt);
        if (d > t.coverage) gk += w * (d - t.coverage) * (q - gt) / d;
      }
      g[2 * k] = gk.x(), g[2 * k + 1] = gk.y();
    }
  }
  void g(const double* x, double* g) override {
    const std::size_t K = q0_.size();
    for (std::size_t k = 0; k < K; ++k) g[k] = (at(x, k) - terms_[k].p).squaredNorm();
    for (std::size_t c = 0; c < pairs_.size(); ++c) {
      const auto [j, k] = pairs_[c];
      g[K + c] = 2.0 * (q0_[k] - q0_[j]).dot(at(x, k) - at(x, j));
    }
  }
  void jac_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r.clear(), c.clear();
    const int K = static_cast<int>(q0_.size());
    for (int k = 0; k < K; ++k)
      for (int a = 0; a < 2; ++a) r.push_back(k), c.push_back(2 * k + a);
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      const auto [j, k] = pairs_[p];
      for (int a = 0; a < 2; ++a) r.push_back(K + static_cast<int>(p)), c.push_back(2 * k + a);
      for (int a = 0; a < 2; ++a) r.push_back(K + static_cast<int>(p)), c.push_back(2 * j + a);
    }
  }
  void jac_values(const double* x, double* v) override {
    std::size_t e = 0;
    for (std::size_t k = 0; k < q0_.size(); ++k) {
      const Vec2 d = 2.0 * (at(x, k) - terms_[k].p);
      v[e++] = d.x(), v[e++] = d.y();
    }
    for (const auto& [j, k] : pairs_) {
      const Vec2 a = 2.0 * (q0_[static_cast<std::size_t>(k)] - q0_[static_cast<std::size_t>(j)]);
      v[e++] = a.x(), v[e++] = a.y(), v[e++] = -a.x(), v[e++] = -a.y();
    }
  }
  void hess_structure(std::vector<int>& r, std::vector<int>& c) const override {
    r.clear(), c.clear();
    for (int k = 0; k < static_cast<int>(q0_.size()); ++k) {
      r.push_back(2 * k), c.push_back(2 * k);
      r.push_back(2 * k + 1), c.push_back(2 * k);
      r.push_back(2 * k + 1), c.push_back(2 * k + 1);
    }
  }
  void hess_values(const double* x, double sigma, const double* lambda, double* v) override {
    for (std::size_t k = 0; k < q0_.size(); ++k) {
      const Vec2 q = at(x, k);
      Eigen::Matrix2d H = L_ * Eigen::Matrix2d::Identity();
      const auto& t = terms_[k];
      const double w = 2.0 * s_.options().coverage_weight / (t.coverage * t.coverage);
      for (const auto& gt : t.gts) {
        const double d = Surrogate::dist(q, gt);
        if (d <= t.coverage) continue;
        const Vec2 u = (q - gt) / d;
        const Eigen::Matrix2d uu = u * u.transpose();
        H += w * (uu + (d - t.coverage) / d * (Eigen::Matrix2d::Identity() - uu));
      }
      H *= sigma;
      H += 2.0 * lambda[k] * Eigen::Matrix2d::Identity();  // speed disc
      v[3 * k] = H(0, 0), v[3 * k + 1] = H(1, 0), v[3 * k + 2] = H(1, 1);
    }
  }

 private:
  const Surrogate& s_;
  const std::vector<UavTerms>& terms_;
  const std::vector<Vec2>& q0_;
  const std::vector<Vec2>& grad_;
  double L_;
  std::vector<std::pair<int, int>> pairs_;
};

}  // namespace

void ScaPlannerOptions::validate() const {
  auto fail = [](const std::string& f, const std::string& why) {
    throw std::invalid_argument("sca." + f + " " + why);
  };
  if (iterations < 1 || iterations > 1000) fail("iterations", "must be in 1..1000");
  if (!(tolerance >= 0.0) || !std::isfinite(tolerance)) fail("tolerance", "must be >= 0");
  if (!(coverage_weight >= 0.0) || !std::isfinite(coverage_weight))
    fail("coverage_weight", "must be finite and >= 0");
  if (!(energy_weight_scale >= 0.0) || !std::isfinite(energy_weight_scale))
    fail("energy_weight_scale", "must be finite and >= 0");
  if (!(curvature_initial > 0.0) || !std::isfinite(curvature_initial))
    fail("curvature_initial", "must be finite and > 0");
  if (ipopt_max_iterations < 1) fail("ipopt_max_iterations", "must be >= 1");
}

ScaPlanner::ScaPlanner(const Scenario& scenario, ScaPlannerOptions options)
    : scenario_(scenario), options_(options), space_(scenario.params) {
  options_.validate();
  scenario_.validate();
}

namespace {

std::vector<UavTerms> make_terms(const Scenario& sc, const std::vector<Vec2>& positions,
                                 const std::vector<std::vector<int>>& gts) {
  std::vector<UavTerms> terms(positions.size());
  const double sigma2 = sc.params.channel.noise_w();
  for (std::size_t k = 0; k < positions.size(); ++k) {
    auto& t = terms[k];
    t.p = positions[k];
    t.coverage = sc.uavs[k].coverage_m;
    for (const int i : gts[k]) t.gts.push_back(sc.gts[static_cast<std::size_t>(i)].position);
    const double share = t.gts.empty() ? 1.0 : static_cast<double>(t.gts.size());
    t.rho = sc.uav_max_power(k) * sc.params.antennas / (share * sigma2);
  }
  return terms;
}

}  // namespace

double ScaPlanner::surrogate(const std::vector<Vec2>& positions, const std::vector<Vec2>& q,
                             const std::vector<std::vector<int>>& gts) const {
  const Surrogate s(scenario_, options_);
  const auto terms = make_terms(scenario_, positions, gts);
  double v = 0.0;
  for (std::size_t k = 0; k < q.size(); ++k) v += s.value(terms[k], q[k]);
  return v;
}

ScaPlan ScaPlanner::plan(const std::vector<Vec2>& positions) const {
  const std::size_t K = scenario_.uavs.size();
  if (positions.size() != K)
    throw std::invalid_argument("sca: expected " + std::to_string(K) + " positions, got " +
                                std::to_string(positions.size()));
  const auto& P = scenario_.params;
  ScaPlan out;
  // GT sets: strongest UAV first claims up to its capacity of the nearest unclaimed GTs.
  {
    const SwarmState view = swarm_state(scenario_, positions);
    ClaimScratch scratch;
    claim_gts(view.uav_positions, view.coverage_m, view.capacity, view.gts, out.gts, scratch);
  }

  const Surrogate s(scenario_, options_);
  const auto terms = make_terms(scenario_, positions, out.gts);
  auto total = [&](const std::vector<Vec2>& q) {
    double v = 0.0;
    for (std::size_t k = 0; k < K; ++k) v += s.value(terms[k], q[k]);
    return v;
  };
  std::vector<Vec2> q = positions;
  double value = total(q);
  out.surrogate.push_back(value);
  double L = options_.curvature_initial;
  for (int l = 0; l < options_.iterations; ++l) {
    std::vector<Vec2> grad(K);
    for (std::size_t k = 0; k < K; ++k) s.smooth(terms[k], q[k], s.nearest_eve(q[k]), &grad[k]);
    bool accepted = false;
    std::vector<Vec2> next;
    double next_value = value;
    for (int tries = 0; tries < 8 && !accepted; ++tries) {
      ScaStep step(s, terms, q, grad, L);
      nlp::SolverOptions so;
      so.tol = 1e-8;
      so.acceptable_tol = 1e-6;
      so.max_iter = options_.ipopt_max_iterations;
      so.mu_init = 1e-2;
      const auto r = nlp::solve(step, so);
      if (r.x.empty()) {
        ++out.solver_failures;
        break;
      }
      next.assign(K, Vec2::Zero());
      for (std::size_t k = 0; k < K; ++k) next[k] = ScaStep::at(r.x.data(), k);
      next_value = total(next);
      if (next_value >= value - 1e-12 * std::max(1.0, std::abs(value))) {
        accepted = true;
      } else {
        ++out.rejected_steps;
        L *= 4.0;
      }
    }
    if (!accepted) break;
    const double gain = next_value - value;
    q = std::move(next);
    value = next_value;
    out.surrogate.push_back(value);
    L = std::max(options_.curvature_initial, 0.5 * L);
    if (gain <= options_.tolerance * std::max(std::abs(value), 1e-3)) break;
  }
  out.continuous = q;

  // Rounding: UAVs in index order take the action landing nearest their SCA position among the
  // safe ones (policy/safe_actions.hpp: no move that leaves the area, none within d_c).
  out.actions.assign(K, space_.encode(0, Direction::kStill));
  const SafeActions safe = SafeActions::for_model(P);
  std::vector<char> mask;
  std::vector<Vec2> next_pos = positions;
  for (std::size_t k = 0; k < K; ++k) {
    double best = std::numeric_limits<double>::infinity();
    safe.admissible(next_pos, k, mask);
    for (int a = 0; a < space_.size(); ++a) {
      if (!mask[static_cast<std::size_t>(a)]) continue;
      const Vec2 to = safe.target(positions[k], a);
      const double d = (to - q[k]).squaredNorm();
      if (d < best - 1e-12) best = d, out.actions[k] = a;
    }
    next_pos[k] = clip_to_area(P, move_target(P, positions[k], space_.decode(out.actions[k])));
  }
  return out;
}

}  // namespace hetuav

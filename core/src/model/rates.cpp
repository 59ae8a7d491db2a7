#include "hetuav/model/rates.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace hetuav {

double convex_step_size(const PrecodingProblem& problem) {
  const std::size_t K = static_cast<std::size_t>(problem.uavs());
  const std::size_t N = static_cast<std::size_t>(problem.gts());
  const std::size_t E = static_cast<std::size_t>(problem.eves());
  std::vector<double> streams(K, 0.0);  // streams of each UAV that transmits
  for (std::size_t k = 0; k < K; ++k)
    if (!problem.served[k].empty())
      streams[k] = 1.0 + static_cast<double>(problem.served[k].size());
  auto heard = [&](const Coverage& cov, std::size_t x, std::size_t own) {
    double t = streams[own];
    for (std::size_t kk = 0; kk < K; ++kk)
      if (kk != own && cov[kk][x]) t += streams[kk];
    return t;
  };
  double terms = 0.0;
  for (std::size_t k = 0; k < K; ++k) {
    if (problem.served[k].empty()) continue;
    for (int i : problem.served[k])
      if (static_cast<std::size_t>(i) < N)
        terms += 3.0 * heard(problem.gt_coverage, static_cast<std::size_t>(i), k);
    for (std::size_t e = 0; e < E; ++e)
      if (problem.eve_coverage[k][e])
        terms += (2.0 + static_cast<double>(problem.served[k].size())) *
                 heard(problem.eve_coverage, e, k);
  }
  double all_streams = 0.0;
  for (double s : streams) all_streams += s;
  const double M = problem.antennas;
  return terms * M * M + all_streams * M * M * M * M;
}

std::vector<int> PrecodingProblem::eves_of(int k) const {
  std::vector<int> out;
  const auto& row = eve_coverage[static_cast<std::size_t>(k)];
  for (std::size_t e = 0; e < row.size(); ++e)
    if (row[e]) out.push_back(static_cast<int>(e));
  return out;
}

int PrecodingProblem::served_count() const {
  int n = 0;
  for (const auto& s : served) n += static_cast<int>(s.size());
  return n;
}

void PrecodingProblem::validate() const {
  if (antennas < 1 || antennas > 64) throw std::invalid_argument("antennas must be in 1..64");
  if (!(std::isfinite(noise_w) && noise_w > 0.0))
    throw std::invalid_argument("noise power must be finite and > 0");
  const std::size_t K = served.size();
  if (K == 0) throw std::invalid_argument("at least one UAV is required");
  if (max_power_w.size() != K || gt_coverage.size() != K || eve_coverage.size() != K ||
      channels.gt.size() != K || channels.eve.size() != K)
    throw std::invalid_argument("per-UAV lists have different lengths");
  for (double p : max_power_w)
    if (!(std::isfinite(p) && p > 0.0)) throw std::invalid_argument("max power must be > 0");
  const int N = gts(), E = eves();
  channels.validate(antennas, N, E);
  for (std::size_t k = 0; k < K; ++k) {
    if (static_cast<int>(gt_coverage[k].size()) != N ||
        static_cast<int>(eve_coverage[k].size()) != E)
      throw std::invalid_argument("coverage rows do not match the node counts");
  }
  std::vector<int> owner(static_cast<std::size_t>(N), -1);
  for (std::size_t k = 0; k < K; ++k)
    for (int i : served[k]) {
      if (i < 0 || i >= N) throw std::invalid_argument("served GT index out of range");
      const auto ui = static_cast<std::size_t>(i);
      if (owner[ui] >= 0) throw std::invalid_argument("a GT is served by two UAVs");
      if (!gt_coverage[k][ui]) throw std::invalid_argument("a served GT is outside coverage");
      owner[ui] = static_cast<int>(k);
    }
}

PrecodingProblem make_problem(const ModelParams& params, const std::vector<Uav>& uavs,
                              const std::vector<Vec2>& positions,
                              const std::vector<GroundNode>& gts,
                              const std::vector<GroundNode>& eves, ChannelSet channels,
                              std::vector<std::vector<int>> served) {
  PrecodingProblem p;
  p.antennas = params.antennas;
  p.noise_w = params.channel.noise_w();
  std::vector<double> radii;
  for (const auto& u : uavs) {
    p.max_power_w.push_back(u.max_power_w.value_or(params.max_power_w));
    radii.push_back(u.coverage_m);
  }
  p.gt_coverage = coverage(positions, radii, gts);
  p.eve_coverage = coverage(positions, radii, eves);
  p.geometry.uav_xy = positions;
  p.geometry.uav_altitude_m.assign(positions.size(), params.altitude_m);
  p.geometry.coverage_m = radii;
  for (const auto& u : uavs) p.geometry.capacity.push_back(u.capacity);
  for (const auto& g : gts) p.geometry.gt_xy.push_back(g.position);
  for (const auto& e : eves) p.geometry.eve_xy.push_back(e.position);
  p.channels = std::move(channels);
  p.served = std::move(served);
  return p;
}

double UavPrecoders::power() const {
  double s = common.squaredNorm();
  for (const auto& v : priv) s += v.squaredNorm();
  return s;
}

Precoders zero_precoders(const PrecodingProblem& problem) {
  Precoders out(static_cast<std::size_t>(problem.uavs()));
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k].common = CVec::Zero(problem.antennas);
    out[k].priv.assign(problem.served[k].size(), CVec::Zero(problem.antennas));
  }
  return out;
}

void check_shapes(const PrecodingProblem& problem, const Precoders& p) {
  if (static_cast<int>(p.size()) != problem.uavs())
    throw std::invalid_argument("precoders: " + std::to_string(p.size()) + " UAVs, expected " +
                                std::to_string(problem.uavs()));
  for (std::size_t k = 0; k < p.size(); ++k) {
    const std::string at = "precoders[" + std::to_string(k) + "]";
    if (p[k].common.size() != problem.antennas)
      throw std::invalid_argument(
          at + ".common has " + std::to_string(p[k].common.size()) +
          " entries, expected antennas = " + std::to_string(problem.antennas));
    if (p[k].priv.size() != problem.served[k].size())
      throw std::invalid_argument(at + ".private has " + std::to_string(p[k].priv.size()) +
                                  " streams, expected one per served GT (" +
                                  std::to_string(problem.served[k].size()) + ")");
    for (const auto& v : p[k].priv)
      if (v.size() != problem.antennas)
        throw std::invalid_argument(at + ".private stream has the wrong length");
    if (!p[k].common.allFinite())
      throw std::invalid_argument(at + ".common has a non-finite entry");
    for (const auto& v : p[k].priv)
      if (!v.allFinite()) throw std::invalid_argument(at + ".private has a non-finite entry");
  }
}

namespace {

inline double rate(double sinr) { return std::log2(1.0 + sinr); }

// sum of a list except entry j (computed directly, no cancellation).
double sum_except(const std::vector<double>& v, std::size_t j) {
  double s = 0.0;
  for (std::size_t a = 0; a < v.size(); ++a)
    if (a != j) s += v[a];
  return s;
}

// The streams of one UAV as seen at one node: common, privates and their total.
struct Seen {
  double common = 0.0;
  std::vector<double> priv;
  double priv_total = 0.0;
  double total() const { return common + priv_total; }
};

Seen seen(const std::vector<double>& g) {
  Seen s;
  s.common = g[0];
  s.priv.assign(g.begin() + 1, g.end());
  for (double v : s.priv) s.priv_total += v;
  return s;
}

std::vector<double> stream_gains(const CVec& h, const UavPrecoders& u) {
  std::vector<double> g;
  g.reserve(u.priv.size() + 1);
  g.push_back(std::norm(h.dot(u.common)));
  for (const auto& p : u.priv) g.push_back(std::norm(h.dot(p)));
  return g;
}

}  // namespace

StreamGains gains_of(const PrecodingProblem& problem, const Precoders& precoders) {
  check_shapes(problem, precoders);
  const std::size_t K = precoders.size();
  StreamGains g;
  g.gt.resize(K);
  g.eve.resize(K);
  for (std::size_t k = 0; k < K; ++k) {
    for (const auto& h : problem.channels.gt[k]) g.gt[k].push_back(stream_gains(h, precoders[k]));
    for (const auto& h : problem.channels.eve[k]) g.eve[k].push_back(stream_gains(h, precoders[k]));
    g.power_w.push_back(precoders[k].power());
  }
  return g;
}

double Evaluation::max_eve_private_rate(int k, std::size_t j) const {
  double m = 0.0;
  for (const auto& link : eve_links)
    if (link.uav == k) m = std::max(m, link.private_rate[j]);
  return m;
}

void update_gains(const PrecodingProblem& problem, const Precoders& precoders, int k,
                  StreamGains& gains) {
  const auto uk = static_cast<std::size_t>(k);
  for (std::size_t i = 0; i < problem.channels.gt[uk].size(); ++i)
    gains.gt[uk][i] = stream_gains(problem.channels.gt[uk][i], precoders[uk]);
  for (std::size_t e = 0; e < problem.channels.eve[uk].size(); ++e)
    gains.eve[uk][e] = stream_gains(problem.channels.eve[uk][e], precoders[uk]);
  gains.power_w[uk] = precoders[uk].power();
}

Evaluation evaluate(const PrecodingProblem& problem, const Precoders& precoders) {
  return evaluate_gains(problem, gains_of(problem, precoders));
}

Evaluation evaluate_gains(const PrecodingProblem& problem, const StreamGains& gains) {
  const std::size_t K = static_cast<std::size_t>(problem.uavs());
  const std::size_t N = static_cast<std::size_t>(problem.gts());
  const std::size_t E = static_cast<std::size_t>(problem.eves());
  const double s2 = problem.noise_w;
  if (gains.gt.size() != K || gains.eve.size() != K || gains.power_w.size() != K)
    throw std::invalid_argument("evaluate_gains: gains have the wrong UAV count");
  for (std::size_t k = 0; k < K; ++k) {
    const std::size_t streams = problem.served[k].size() + 1;
    if (gains.gt[k].size() != N || gains.eve[k].size() != E)
      throw std::invalid_argument("evaluate_gains: gains have the wrong node count");
    for (const auto& g : gains.gt[k])
      if (g.size() != streams) throw std::invalid_argument("evaluate_gains: wrong stream count");
    for (const auto& g : gains.eve[k])
      if (g.size() != streams) throw std::invalid_argument("evaluate_gains: wrong stream count");
  }

  // Total power Q(k, x) of each UAV at each node (0 for a silent UAV); the interference a node
  // sees when it listens to UAV k is Iin = sum_{k' != k} A_k'x Q(k', x).
  std::vector<std::vector<double>> q_gt(K, std::vector<double>(N, 0.0));
  std::vector<std::vector<double>> q_eve(K, std::vector<double>(E, 0.0));
  for (std::size_t k = 0; k < K; ++k) {
    if (problem.served[k].empty()) continue;
    for (std::size_t i = 0; i < N; ++i) q_gt[k][i] = seen(gains.gt[k][i]).total();
    for (std::size_t e = 0; e < E; ++e) q_eve[k][e] = seen(gains.eve[k][e]).total();
  }
  auto interference_gt = [&](std::size_t k, std::size_t i) {
    double s = 0.0;
    for (std::size_t kk = 0; kk < K; ++kk)
      if (kk != k && problem.gt_coverage[kk][i]) s += q_gt[kk][i];
    return s;
  };
  auto interference_eve = [&](std::size_t k, std::size_t e) {
    double s = 0.0;
    for (std::size_t kk = 0; kk < K; ++kk)
      if (kk != k && problem.eve_coverage[kk][e]) s += q_eve[kk][e];
    return s;
  };

  Evaluation ev;
  ev.gts.assign(N, GtEval{});
  ev.uavs.assign(K, UavEval{});
  double fmin = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < K; ++k) {
    const auto& served = problem.served[k];
    UavEval& ue = ev.uavs[k];
    ue.power_w = served.empty() ? 0.0 : gains.power_w[k];
    ev.power_violation = std::max(ev.power_violation, ue.power_w / problem.max_power_w[k] - 1.0);
    if (served.empty()) continue;

    // Eves overhearing UAV k.
    std::vector<double> max_eve_private(served.size(), 0.0);
    double max_eve_common = 0.0;
    for (int e : problem.eves_of(static_cast<int>(k))) {
      const auto ue_ = static_cast<std::size_t>(e);
      const Seen s = seen(gains.eve[k][ue_]);
      const double base = interference_eve(k, ue_) + s2;
      EveLinkEval link;
      link.uav = static_cast<int>(k);
      link.eve = e;
      link.common_sinr = s.common / (s.priv_total + base);
      link.common_rate = rate(link.common_sinr);
      max_eve_common = std::max(max_eve_common, link.common_rate);
      for (std::size_t j = 0; j < served.size(); ++j) {
        const double sinr = s.priv[j] / (s.common + sum_except(s.priv, j) + base);
        link.private_sinr.push_back(sinr);
        link.private_rate.push_back(rate(sinr));
        max_eve_private[j] = std::max(max_eve_private[j], link.private_rate.back());
      }
      ev.eve_links.push_back(std::move(link));
    }

    // GTs served by UAV k.
    double min_common = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < served.size(); ++j) {
      const auto i = static_cast<std::size_t>(served[j]);
      const Seen s = seen(gains.gt[k][i]);
      const double base = interference_gt(k, i) + s2;
      GtEval& g = ev.gts[i];
      g.uav = static_cast<int>(k);
      g.common_sinr = s.common / (s.priv_total + base);
      g.private_sinr = s.priv[j] / (sum_except(s.priv, j) + base);
      g.common_rate = rate(g.common_sinr);
      g.private_rate = rate(g.private_sinr);
      g.private_secrecy = std::max(0.0, g.private_rate - max_eve_private[j]);
      min_common = std::min(min_common, g.common_rate);
    }
    ue.min_gt_common_rate = min_common;
    ue.max_eve_common_rate = max_eve_common;
    ue.common_secrecy = std::max(0.0, min_common - max_eve_common);
    ev.common_violation = std::max(ev.common_violation, max_eve_common - min_common);
    const double share = ue.common_secrecy / static_cast<double>(served.size());
    for (int i : served) {
      GtEval& g = ev.gts[static_cast<std::size_t>(i)];
      g.secrecy = share + g.private_secrecy;
      ev.sum_secrecy += g.secrecy;
      fmin = std::min(fmin, g.secrecy);
      ++ev.served;
    }
  }
  ev.objective = ev.served > 0 ? fmin : 0.0;
  ev.power_violation = std::max(0.0, ev.power_violation);
  ev.common_violation = std::max(0.0, ev.common_violation);
  return ev;
}

}  // namespace hetuav

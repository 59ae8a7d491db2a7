#include "hetuav/model/channel.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "hetuav/model/random.hpp"

namespace hetuav {

double elevation_deg(double altitude_m, double distance3d_m) {
  return (180.0 / std::numbers::pi) * std::asin(std::min(1.0, altitude_m / distance3d_m));
}

double los_probability(const ChannelParams& p, double elevation) {
  return 1.0 / (1.0 + p.los_a * std::exp(-p.los_b * (elevation - p.los_a)));
}

double path_loss_db(const ChannelParams& p, double altitude_m, double horizontal_m) {
  const double d = std::hypot(horizontal_m, altitude_m);
  const double fspl = 20.0 * std::log10(4.0 * std::numbers::pi * p.carrier_hz * d / kSpeedOfLight);
  const double plos = los_probability(p, elevation_deg(altitude_m, d));
  return fspl + plos * p.eta_los_db + (1.0 - plos) * p.eta_nlos_db;
}

double path_gain(const ChannelParams& p, double altitude_m, double horizontal_m) {
  return std::pow(10.0, -path_loss_db(p, altitude_m, horizontal_m) / 10.0);
}

void ChannelSet::validate(int antennas, int num_gts, int num_eves) const {
  if (gt.size() != eve.size())
    throw std::invalid_argument("channels: gt and eve lists have different UAV counts");
  for (std::size_t k = 0; k < gt.size(); ++k) {
    if (static_cast<int>(gt[k].size()) != num_gts)
      throw std::invalid_argument("channels.gt[" + std::to_string(k) + "] has " +
                                  std::to_string(gt[k].size()) + " entries, expected " +
                                  std::to_string(num_gts));
    if (static_cast<int>(eve[k].size()) != num_eves)
      throw std::invalid_argument("channels.eve[" + std::to_string(k) + "] has " +
                                  std::to_string(eve[k].size()) + " entries, expected " +
                                  std::to_string(num_eves));
    for (const auto* list : {&gt[k], &eve[k]})
      for (const auto& h : *list) {
        if (h.size() != antennas)
          throw std::invalid_argument("channels: a vector has " + std::to_string(h.size()) +
                                      " entries, expected antennas = " + std::to_string(antennas));
        if (!h.allFinite()) throw std::invalid_argument("channels: non-finite entry");
      }
  }
}

CVec rayleigh_fading(int antennas, std::uint64_t seed, std::uint64_t slot, int uav, NodeKind kind,
                     int node) {
  Rng rng = Rng::keyed({seed, slot, static_cast<std::uint64_t>(uav),
                        static_cast<std::uint64_t>(kind), static_cast<std::uint64_t>(node)});
  CVec g(antennas);
  const double s = std::sqrt(0.5);  // E|g_m|^2 = 1
  for (int m = 0; m < antennas; ++m) {
    const double re = rng.normal();
    const double im = rng.normal();
    g[m] = {s * re, s * im};
  }
  return g;
}

ChannelSet generate_channels(const ModelParams& params, const std::vector<Vec2>& uav_positions,
                             const std::vector<GroundNode>& gts,
                             const std::vector<GroundNode>& eves, std::uint64_t seed,
                             std::uint64_t slot) {
  return generate_channels(params, uav_positions,
                           std::vector<double>(uav_positions.size(), params.altitude_m), gts, eves,
                           seed, slot);
}

ChannelSet generate_channels(const ModelParams& params, const std::vector<Vec2>& uav_positions,
                             const std::vector<double>& altitudes,
                             const std::vector<GroundNode>& gts,
                             const std::vector<GroundNode>& eves, std::uint64_t seed,
                             std::uint64_t slot) {
  if (altitudes.size() != uav_positions.size())
    throw std::invalid_argument("generate_channels: one altitude per UAV is required");
  ChannelSet cs;
  const int K = static_cast<int>(uav_positions.size());
  cs.gt.resize(uav_positions.size());
  cs.eve.resize(uav_positions.size());
  auto link = [&](int k, const Vec2& node, NodeKind kind, int idx) {
    const auto uk = static_cast<std::size_t>(k);
    const double r = (uav_positions[uk] - node).norm();
    const double amp = std::sqrt(path_gain(params.channel, altitudes[uk], r));
    return CVec(amp * rayleigh_fading(params.antennas, seed, slot, k, kind, idx));
  };
  for (int k = 0; k < K; ++k) {
    auto& g = cs.gt[static_cast<std::size_t>(k)];
    auto& e = cs.eve[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < gts.size(); ++i)
      g.push_back(link(k, gts[i].position, NodeKind::kGt, static_cast<int>(i)));
    for (std::size_t j = 0; j < eves.size(); ++j)
      e.push_back(link(k, eves[j].position, NodeKind::kEve, static_cast<int>(j)));
  }
  return cs;
}

}  // namespace hetuav

#include "hetuav/policy/observation.hpp"

#include <stdexcept>

namespace hetuav {

SwarmState swarm_state(const Scenario& sc, const std::vector<Vec2>& positions) {
  if (positions.size() != sc.uavs.size())
    throw std::invalid_argument("swarm_state: one position per UAV expected");
  SwarmState s;
  s.area_m = sc.params.area_m;
  s.uav_positions = positions;
  for (const auto& u : sc.uavs) {
    s.coverage_m.push_back(u.coverage_m);
    s.capacity.push_back(u.capacity);
  }
  for (const auto& g : sc.gts) s.gts.push_back(g.position);
  for (const auto& e : sc.eves) s.eves.push_back(e.position);
  return s;
}

void encode_observation(const SwarmState& s, int k, TokenMatrix& out) {
  out.resize(s.tokens(), kTokenFeatures);
  encode_observation_into(s, k, out);
}

int encode_observation_into(const SwarmState& s, int k, TokenMatrix& out) {
  const int K = static_cast<int>(s.uav_positions.size());
  if (k < 0 || k >= K) throw std::invalid_argument("encode_observation: UAV index out of range");
  if (s.coverage_m.size() != s.uav_positions.size() || s.capacity.size() != s.uav_positions.size())
    throw std::invalid_argument("encode_observation: per-UAV lists differ in length");
  const double D = s.area_m;
  const int n = s.tokens();
  if (out.rows() < n || out.cols() != kTokenFeatures) out.resize(n, kTokenFeatures);
  out.topRows(n).setZero();
  const Vec2& self = s.uav_positions[static_cast<std::size_t>(k)];
  int row = 0;
  auto uav_token = [&](int j, int type, const Vec2& xy) {
    out(row, type) = 1.0f;
    out(row, 4) = static_cast<float>(xy.x() / D);
    out(row, 5) = static_cast<float>(xy.y() / D);
    out(row, 6) = static_cast<float>(s.coverage_m[static_cast<std::size_t>(j)] / D);
    out(row, 7) = static_cast<float>(s.capacity[static_cast<std::size_t>(j)] / kCapacityScale);
    ++row;
  };
  uav_token(k, 0, self);
  for (int j = 0; j < K; ++j)
    if (j != k) uav_token(j, 1, self - s.uav_positions[static_cast<std::size_t>(j)]);
  for (const auto& g : s.gts) {
    out(row, 2) = 1.0f;
    out(row, 4) = static_cast<float>((self - g).x() / D);
    out(row, 5) = static_cast<float>((self - g).y() / D);
    ++row;
  }
  for (const auto& e : s.eves) {
    out(row, 3) = 1.0f;
    out(row, 4) = static_cast<float>((self - e).x() / D);
    out(row, 5) = static_cast<float>((self - e).y() / D);
    ++row;
  }
  return n;
}

}  // namespace hetuav

#include "hetuav/policy/observation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hetuav/model/association.hpp"
#include "hetuav/policy/actions.hpp"

namespace hetuav {

std::string_view TokenLayout::name() const {
  return version == TokenVersion::kV1 ? "hetuav-tokens-v1" : "hetuav-tokens-v2";
}

std::optional<TokenVersion> TokenLayout::version_named(std::string_view name) {
  if (name == "hetuav-tokens-v1") return TokenVersion::kV1;
  if (name == "hetuav-tokens-v2") return TokenVersion::kV2;
  return std::nullopt;
}

TokenLayout TokenLayout::of(TokenVersion version, const ModelParams& params) {
  TokenLayout l;
  l.version = version;
  l.speed_scale_mps = ActionSpace(params).speed_levels().back();
  l.validate();
  return l;
}

void TokenLayout::validate() const {
  if (!(speed_scale_mps > 0.0) || !std::isfinite(speed_scale_mps))
    throw std::invalid_argument("token layout: speed scale must be finite and > 0");
}

SwarmState swarm_state(const Scenario& sc, const std::vector<Vec2>& positions,
                       const std::vector<int>& previous_moves) {
  if (positions.size() != sc.uavs.size())
    throw std::invalid_argument("swarm_state: one position per UAV expected");
  if (!previous_moves.empty() && previous_moves.size() != sc.uavs.size())
    throw std::invalid_argument("swarm_state: one previous move per UAV (or none) expected");
  SwarmState s;
  s.area_m = sc.params.area_m;
  s.uav_positions = positions;
  for (const auto& u : sc.uavs) {
    s.coverage_m.push_back(u.coverage_m);
    s.capacity.push_back(u.capacity);
  }
  for (const auto& g : sc.gts) s.gts.push_back(g.position);
  for (const auto& e : sc.eves) s.eves.push_back(e.position);
  if (!previous_moves.empty()) {
    const ActionSpace space(sc.params);
    for (const int m : previous_moves) {
      const Action a = space.decode(m);  // names the move when it is not one
      s.previous_velocity_mps.push_back(direction_vector(a.direction) * a.speed_mps);
    }
  }
  return s;
}

void encode_observation(const SwarmState& s, int k, TokenMatrix& out, const TokenLayout& layout) {
  out.resize(s.tokens(), layout.features());
  encode_observation_into(s, k, out, layout);
}

namespace {

void check_state(const SwarmState& s, int k) {
  const std::size_t K = s.uav_positions.size();
  if (k < 0 || k >= static_cast<int>(K))
    throw std::invalid_argument("encode_observation: UAV index out of range");
  if (s.coverage_m.size() != K || s.capacity.size() != K)
    throw std::invalid_argument("encode_observation: per-UAV lists differ in length");
  if (!s.previous_velocity_mps.empty() && s.previous_velocity_mps.size() != K)
    throw std::invalid_argument("encode_observation: one previous velocity per UAV (or none)");
}

// v2's columns 8..14 (v1's are written already).
void encode_v2(const SwarmState& s, int k, TokenMatrix& out, const TokenLayout& layout,
               const std::vector<int>& owner) {
  const int K = static_cast<int>(s.uav_positions.size());
  const auto ku = static_cast<std::size_t>(k);
  const Vec2& self = s.uav_positions[ku];
  const double C = s.coverage_m[ku];
  // A UAV without coverage has no coverage scale: its offsets are given in units of D.
  const double unit = C > 0.0 ? C : s.area_m;
  auto offset = [&](int row, const Vec2& d) {
    out(row, 8) =
        static_cast<float>(std::clamp(d.x() / unit, -kCoverageOffsetClip, kCoverageOffsetClip));
    out(row, 9) =
        static_cast<float>(std::clamp(d.y() / unit, -kCoverageOffsetClip, kCoverageOffsetClip));
  };
  auto velocity = [&](int row, int j) {
    if (s.previous_velocity_mps.empty()) return;
    const Vec2& v = s.previous_velocity_mps[static_cast<std::size_t>(j)];
    out(row, 10) = static_cast<float>(v.x() / layout.speed_scale_mps);
    out(row, 11) = static_cast<float>(v.y() / layout.speed_scale_mps);
  };
  auto covered = [&](int row, const Vec2& d) { out(row, 14) = d.norm() <= C ? 1.0f : 0.0f; };
  int row = 0;
  velocity(row++, k);
  for (int j = 0; j < K; ++j) {
    if (j == k) continue;
    offset(row, self - s.uav_positions[static_cast<std::size_t>(j)]);
    velocity(row++, j);
  }
  for (std::size_t i = 0; i < s.gts.size(); ++i, ++row) {
    const Vec2 d = self - s.gts[i];
    offset(row, d);
    out(row, 12) = owner[i] == k ? 1.0f : 0.0f;
    out(row, 13) = owner[i] >= 0 && owner[i] != k ? 1.0f : 0.0f;
    covered(row, d);
  }
  for (const auto& e : s.eves) {
    offset(row, self - e);
    covered(row++, self - e);
  }
}

}  // namespace

void claim_owners(const SwarmState& s, std::vector<int>& owner) {
  // Per-thread storage that only grows: no allocation once warm.
  thread_local ClaimScratch scratch;
  claim_owners(s.uav_positions, s.coverage_m, s.capacity, s.gts, owner, scratch);
}

int encode_observation_into(const SwarmState& s, int k, TokenMatrix& out, const TokenLayout& layout,
                            const std::vector<int>* gt_owner) {
  check_state(s, k);
  const int K = static_cast<int>(s.uav_positions.size());
  const double D = s.area_m;
  const int n = s.tokens();
  const int F = layout.features();
  if (out.rows() < n || out.cols() != F) out.resize(n, F);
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
  auto ground_token = [&](int type, const Vec2& p) {
    out(row, type) = 1.0f;
    out(row, 4) = static_cast<float>((self - p).x() / D);
    out(row, 5) = static_cast<float>((self - p).y() / D);
    ++row;
  };
  for (const auto& g : s.gts) ground_token(2, g);
  for (const auto& e : s.eves) ground_token(3, e);
  if (layout.version == TokenVersion::kV2) {
    thread_local std::vector<int> own;
    if (!gt_owner) claim_owners(s, own);
    const std::vector<int>& owner = gt_owner ? *gt_owner : own;
    if (owner.size() != s.gts.size())
      throw std::invalid_argument("encode_observation: one claim owner per GT expected");
    encode_v2(s, k, out, layout, owner);
  }
  return n;
}

}  // namespace hetuav

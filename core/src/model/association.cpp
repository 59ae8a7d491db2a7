#include "hetuav/model/association.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <tuple>

namespace hetuav {

Coverage coverage(const std::vector<Vec2>& uav_positions, const std::vector<double>& coverage_m,
                  const std::vector<GroundNode>& nodes) {
  if (uav_positions.size() != coverage_m.size())
    throw std::invalid_argument("coverage: positions and radii differ in length");
  Coverage a(uav_positions.size(), std::vector<bool>(nodes.size(), false));
  for (std::size_t k = 0; k < uav_positions.size(); ++k)
    for (std::size_t x = 0; x < nodes.size(); ++x)
      a[k][x] = (uav_positions[k] - nodes[x].position).norm() <= coverage_m[k];
  return a;
}

int Association::served_count() const {
  int n = 0;
  for (const auto& s : served) n += static_cast<int>(s.size());
  return n;
}

Association greedy_association(const Coverage& gt_coverage, const std::vector<int>& capacity,
                               const ChannelSet& channels) {
  const std::size_t K = gt_coverage.size();
  if (capacity.size() != K || channels.gt.size() != K)
    throw std::invalid_argument("greedy_association: UAV counts differ");
  struct Candidate {
    double gain;
    int k, i;
  };
  std::vector<Candidate> cand;
  std::size_t N = 0;
  for (std::size_t k = 0; k < K; ++k) {
    N = std::max(N, gt_coverage[k].size());
    for (std::size_t i = 0; i < gt_coverage[k].size(); ++i)
      if (gt_coverage[k][i])
        cand.push_back({channels.gt[k][i].squaredNorm(), static_cast<int>(k), static_cast<int>(i)});
  }
  std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
    if (a.gain != b.gain) return a.gain > b.gain;
    return std::tie(a.k, a.i) < std::tie(b.k, b.i);
  });
  Association out;
  out.served.assign(K, {});
  out.gt_uav.assign(N, -1);
  for (const auto& c : cand) {
    auto& s = out.served[static_cast<std::size_t>(c.k)];
    if (out.gt_uav[static_cast<std::size_t>(c.i)] < 0 &&
        static_cast<int>(s.size()) < capacity[static_cast<std::size_t>(c.k)]) {
      out.gt_uav[static_cast<std::size_t>(c.i)] = c.k;
      s.push_back(c.i);
    }
  }
  for (auto& s : out.served) std::sort(s.begin(), s.end());
  return out;
}

std::optional<AssignmentViolation> check_assignment(const std::vector<std::vector<int>>& served,
                                                    const Coverage& gt_coverage,
                                                    const std::vector<int>& capacity) {
  const std::size_t K = gt_coverage.size();
  if (served.size() != K)
    return AssignmentViolation{-1, -1,
                               "assignment has " + std::to_string(served.size()) +
                                   " entries, expected one per UAV (" + std::to_string(K) + ")"};
  const std::size_t N = K ? gt_coverage[0].size() : 0;
  std::vector<int> owner(N, -1);
  for (std::size_t k = 0; k < K; ++k) {
    const int kk = static_cast<int>(k);
    if (static_cast<int>(served[k].size()) > capacity[k])
      return AssignmentViolation{kk, -1,
                                 "UAV " + std::to_string(k) + " is assigned " +
                                     std::to_string(served[k].size()) + " GTs, capacity is " +
                                     std::to_string(capacity[k])};
    for (std::size_t j = 0; j < served[k].size(); ++j) {
      const int i = served[k][j];
      const int jj = static_cast<int>(j);
      if (i < 0 || static_cast<std::size_t>(i) >= N)
        return AssignmentViolation{kk, jj, "GT index " + std::to_string(i) + " out of range"};
      const auto ui = static_cast<std::size_t>(i);
      if (owner[ui] >= 0)
        return AssignmentViolation{kk, jj,
                                   "GT " + std::to_string(i) + " is assigned to UAVs " +
                                       std::to_string(owner[ui]) + " and " + std::to_string(k)};
      if (!gt_coverage[k][ui])
        return AssignmentViolation{
            kk, jj,
            "GT " + std::to_string(i) + " is outside the coverage of UAV " + std::to_string(k)};
      owner[ui] = kk;
    }
  }
  return std::nullopt;
}

void claim_owners(const std::vector<Vec2>& uavs, const std::vector<double>& coverage_m,
                  const std::vector<int>& capacity, const std::vector<Vec2>& gts,
                  std::vector<int>& owner, ClaimScratch& w) {
  const std::size_t K = uavs.size();
  if (coverage_m.size() != K || capacity.size() != K)
    throw std::invalid_argument("claim_gts: per-UAV lists differ in length");
  w.order.resize(K);
  for (std::size_t k = 0; k < K; ++k) w.order[k] = static_cast<int>(k);
  auto strength = [&](int k) {
    return capacity[static_cast<std::size_t>(k)] * coverage_m[static_cast<std::size_t>(k)];
  };
  // std::sort with the index as tie-break: the stable order without stable_sort's buffer.
  std::sort(w.order.begin(), w.order.end(), [&](int a, int b) {
    return strength(a) != strength(b) ? strength(a) > strength(b) : a < b;
  });
  owner.assign(gts.size(), -1);
  for (const int k : w.order) {
    w.free.clear();
    for (std::size_t i = 0; i < gts.size(); ++i)
      if (owner[i] < 0) w.free.push_back(static_cast<int>(i));
    const Vec2 p = uavs[static_cast<std::size_t>(k)];
    auto d2 = [&](int i) { return (gts[static_cast<std::size_t>(i)] - p).squaredNorm(); };
    const std::size_t take =
        std::min(w.free.size(),
                 static_cast<std::size_t>(std::max(capacity[static_cast<std::size_t>(k)], 0)));
    // Only the nearest `take` matter: partial_sort allocates nothing.
    std::partial_sort(w.free.begin(), w.free.begin() + static_cast<std::ptrdiff_t>(take),
                      w.free.end(),
                      [&](int a, int b) { return d2(a) != d2(b) ? d2(a) < d2(b) : a < b; });
    for (std::size_t j = 0; j < take; ++j) owner[static_cast<std::size_t>(w.free[j])] = k;
  }
}

void claim_gts(const std::vector<Vec2>& uavs, const std::vector<double>& coverage_m,
               const std::vector<int>& capacity, const std::vector<Vec2>& gts,
               std::vector<std::vector<int>>& sets, ClaimScratch& w) {
  std::vector<int> owner;
  claim_owners(uavs, coverage_m, capacity, gts, owner, w);
  sets.assign(uavs.size(), {});
  for (std::size_t i = 0; i < gts.size(); ++i)
    if (owner[i] >= 0) sets[static_cast<std::size_t>(owner[i])].push_back(static_cast<int>(i));
  for (std::size_t k = 0; k < sets.size(); ++k) {
    auto d2 = [&](int i) { return (gts[static_cast<std::size_t>(i)] - uavs[k]).squaredNorm(); };
    std::sort(sets[k].begin(), sets[k].end(),
              [&](int a, int b) { return d2(a) != d2(b) ? d2(a) < d2(b) : a < b; });
  }
}

}  // namespace hetuav

#include "hetuav/model/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

#include "hetuav/model/energy.hpp"
#include "hetuav/model/random.hpp"

namespace hetuav {
namespace {

bool inside(const Vec2& p, double area) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && p.x() >= 0.0 && p.y() >= 0.0 &&
         p.x() <= area && p.y() <= area;
}

Vec2 clip(Vec2 p, double area) {
  return Vec2(std::clamp(p.x(), 0.0, area), std::clamp(p.y(), 0.0, area));
}

// Stream identifiers of the scenario generator (one keyed stream per purpose).
enum Stream : std::uint64_t { kHotspotCentres = 11, kGts = 12, kEves = 13, kUavAttributes = 14 };

}  // namespace

void HotspotGenerator::validate() const {
  if (hotspots < 1) throw std::invalid_argument("hotspots must be >= 1");
  if (!(hotspot_fraction >= 0.0 && hotspot_fraction <= 1.0))
    throw std::invalid_argument("hotspot_fraction must be in [0, 1]");
  if (!(std::isfinite(spread_m) && spread_m > 0.0))
    throw std::invalid_argument("spread_m must be finite and > 0");
  if (tail_dof < 0) throw std::invalid_argument("tail_dof must be >= 0");
  if (!(centre_margin >= 0.0 && centre_margin < 0.5))
    throw std::invalid_argument("centre_margin must be in [0, 0.5)");
}

void Scenario::validate() const {
  params.validate();
  const double D = params.area_m;
  if (uavs.empty()) throw std::invalid_argument("uavs: at least one UAV is required");
  for (std::size_t k = 0; k < uavs.size(); ++k) {
    const auto& u = uavs[k];
    const std::string at = "uavs[" + std::to_string(k) + "]";
    if (!inside(u.position, D)) throw std::invalid_argument(at + ".position outside [0, D]^2");
    if (!(std::isfinite(u.coverage_m) && u.coverage_m >= 0.0))
      throw std::invalid_argument(at + ".coverage_m must be finite and >= 0");
    if (u.capacity < 0) throw std::invalid_argument(at + ".capacity must be >= 0");
    if (u.max_power_w && !(std::isfinite(*u.max_power_w) && *u.max_power_w > 0.0))
      throw std::invalid_argument(at + ".max_power_w must be finite and > 0");
    for (std::size_t j = 0; j < k; ++j) {
      if ((uavs[j].position - u.position).norm() < params.collision_m)
        throw std::invalid_argument(at + " starts closer than collision_m to uavs[" +
                                    std::to_string(j) + "]");
    }
  }
  for (std::size_t i = 0; i < gts.size(); ++i)
    if (!inside(gts[i].position, D))
      throw std::invalid_argument("gts[" + std::to_string(i) + "].position outside [0, D]^2");
  for (std::size_t e = 0; e < eves.size(); ++e)
    if (!inside(eves[e].position, D))
      throw std::invalid_argument("eves[" + std::to_string(e) + "].position outside [0, D]^2");
}

double Scenario::w_sr() const {
  if (params.w_sr) return *params.w_sr;
  return gts.empty() ? 0.0 : 1.0 / static_cast<double>(gts.size());
}

double Scenario::w_ec() const {
  if (params.w_ec) return *params.w_ec;
  const double hover = propulsion_power(params.propulsion, 0.0) * params.slot_s;
  return 1.0 / (static_cast<double>(uavs.size()) * hover);
}

std::vector<Vec2> hotspot_centres(const HotspotGenerator& gen, double area_m, std::uint64_t seed) {
  gen.validate();
  Rng rng = Rng::keyed({seed, kHotspotCentres});
  std::vector<Vec2> centres;
  const double lo = gen.centre_margin * area_m, hi = (1.0 - gen.centre_margin) * area_m;
  for (int h = 0; h < gen.hotspots; ++h) {
    const double x = rng.uniform(lo, hi);
    const double y = rng.uniform(lo, hi);
    centres.emplace_back(x, y);
  }
  return centres;
}

std::vector<GroundNode> generate_hotspot_gts(const HotspotGenerator& gen, int count, double area_m,
                                             std::uint64_t seed) {
  if (count < 0) throw std::invalid_argument("count must be >= 0");
  const std::vector<Vec2> centres = hotspot_centres(gen, area_m, seed);
  const int clustered = static_cast<int>(std::lround(gen.hotspot_fraction * count));
  Rng rng = Rng::keyed({seed, kGts});
  std::vector<GroundNode> out;
  out.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    Vec2 p;
    if (i < clustered) {
      const Vec2& c = centres[static_cast<std::size_t>(i % gen.hotspots)];
      const double dx = gen.tail_dof > 0 ? rng.student_t(gen.tail_dof) : rng.normal();
      const double dy = gen.tail_dof > 0 ? rng.student_t(gen.tail_dof) : rng.normal();
      p = clip(c + gen.spread_m * Vec2(dx, dy), area_m);
    } else {
      const double x = rng.uniform(0.0, area_m);
      const double y = rng.uniform(0.0, area_m);
      p = Vec2(x, y);
    }
    out.push_back({p});
  }
  return out;
}

std::vector<GroundNode> generate_uniform_nodes(int count, double area_m, std::uint64_t seed,
                                               std::uint64_t stream) {
  if (count < 0) throw std::invalid_argument("count must be >= 0");
  Rng rng = Rng::keyed({seed, stream});
  std::vector<GroundNode> out;
  for (int i = 0; i < count; ++i) {
    const double x = rng.uniform(0.0, area_m);
    const double y = rng.uniform(0.0, area_m);
    out.push_back({Vec2(x, y)});
  }
  return out;
}

std::vector<std::string> builtin_scenario_names() {
  return {"paper-4uav", "scale-2", "scale-4", "scale-6", "scale-8", "scale-10"};
}

namespace {

Scenario make_paper_4uav(std::uint64_t seed) {
  Scenario s;
  s.name = "paper-4uav";
  s.seed = seed;
  s.params.area_m = 400.0;
  s.params.slots = 40;
  const double xs[4][2] = {{175, 175}, {225, 225}, {175, 225}, {225, 175}};
  const double cov[4] = {50, 75, 25, 50};
  const int cap[4] = {5, 7, 3, 5};
  for (int k = 0; k < 4; ++k) s.uavs.push_back({Vec2(xs[k][0], xs[k][1]), cov[k], cap[k], {}});
  HotspotGenerator gen;  // 4 hot spots, 80 % Gaussian with 30 m spread, 20 % uniform
  s.gts = generate_hotspot_gts(gen, 32, s.params.area_m, seed);
  s.eves = generate_uniform_nodes(5, s.params.area_m, seed, kEves);
  return s;
}

Scenario make_scale(int nk, std::uint64_t seed) {
  Scenario s;
  s.name = "scale-" + std::to_string(nk);
  s.seed = seed;
  s.params.area_m = 800.0;
  s.params.slots = 20;
  // UAVs start on a ring of radius 60 m around the centre (at least 2*60*sin(pi/10) = 37 m apart
  // for 10 UAVs), with coverage ~ U[80, 120] m and capacity ~ U{5..15} from the seed.
  Rng rng = Rng::keyed({seed, kUavAttributes, static_cast<std::uint64_t>(nk)});
  const double c = s.params.area_m / 2.0, radius = 60.0;
  for (int k = 0; k < nk; ++k) {
    const double a = 2.0 * std::numbers::pi * k / nk + std::numbers::pi / 4.0;
    Uav u;
    u.position = Vec2(c + radius * std::cos(a), c + radius * std::sin(a));
    u.coverage_m = rng.uniform(80.0, 120.0);
    u.capacity = static_cast<int>(rng.uniform_int(5, 15));
    s.uavs.push_back(u);
  }
  HotspotGenerator gen;
  gen.hotspots = 4;
  gen.hotspot_fraction = 0.8;
  gen.spread_m = 40.0;
  gen.tail_dof = 3;  // Student-t(3) offsets: fat-tailed clusters
  s.gts = generate_hotspot_gts(gen, 100, s.params.area_m, seed);
  s.eves = generate_uniform_nodes(5, s.params.area_m, seed, kEves);
  return s;
}

}  // namespace

Scenario make_builtin_scenario(const std::string& name, std::uint64_t seed) {
  Scenario s;
  if (name == "paper-4uav") {
    s = make_paper_4uav(seed);
  } else if (name.rfind("scale-", 0) == 0) {
    const std::string tail = name.substr(6);
    const int nk = (tail == "2" || tail == "4" || tail == "6" || tail == "8" || tail == "10")
                       ? std::stoi(tail)
                       : -1;
    if (nk < 0) throw std::invalid_argument("unknown scenario '" + name + "'");
    s = make_scale(nk, seed);
  } else {
    throw std::invalid_argument("unknown scenario '" + name + "'");
  }
  s.validate();
  return s;
}

std::vector<int> uavs_by_strength(const Scenario& scenario) {
  std::vector<int> order(scenario.uavs.size());
  std::iota(order.begin(), order.end(), 0);
  auto strength = [&](int k) {
    const auto& u = scenario.uavs[static_cast<std::size_t>(k)];
    return u.capacity * u.coverage_m;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return strength(a) > strength(b); });
  return order;
}

}  // namespace hetuav

#include "hetuav/api/scenario_json.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "hetuav/api/json_reader.hpp"

namespace hetuav::api {
namespace {

constexpr Range kPositive{0.0, std::numeric_limits<double>::max(), true, false};
constexpr Range kNonNegative{0.0, std::numeric_limits<double>::max(), false, false};
constexpr Range kFinite{};

json position(const Vec2& p, double z) { return json::array({p.x(), p.y(), z}); }

Vec2 read_position(const json& j, const std::string& ptr, double area, double z_expected,
                   const char* what) {
  read_array(j, ptr, 2, 3);
  const Range in_area{0.0, area};
  const double x = read_number(j[0], child_pointer(ptr, 0), in_area);
  const double y = read_number(j[1], child_pointer(ptr, 1), in_area);
  if (j.size() == 3) {
    const std::string zp = child_pointer(ptr, 2);
    const double z = read_number(j[2], zp, kFinite);
    if (std::abs(z - z_expected) > 1e-9)
      throw ApiError(
          ErrorCode::kOutOfRange, zp,
          std::string(what) + " altitude " + zp + " must be " + std::to_string(z_expected));
  }
  return {x, y};
}

json params_to_json(const ModelParams& p) {
  json j;
  j["area_m"] = p.area_m;
  j["altitude_m"] = p.altitude_m;
  j["antennas"] = p.antennas;
  j["max_power_w"] = p.max_power_w;
  const auto& c = p.channel;
  j["channel"] = {{"carrier_hz", c.carrier_hz},
                  {"los_a", c.los_a},
                  {"los_b", c.los_b},
                  {"eta_los_db", c.eta_los_db},
                  {"eta_nlos_db", c.eta_nlos_db},
                  {"noise_psd_dbm_hz", c.noise_psd_dbm_hz},
                  {"bandwidth_hz", c.bandwidth_hz}};
  const auto& q = p.propulsion;
  j["propulsion"] = {{"d0", q.d0},       {"rho", q.rho}, {"s", q.s},   {"A", q.A},
                     {"U_tip", q.U_tip}, {"P0", q.P0},   {"P1", q.P1}, {"v0", q.v0}};
  j["slot_s"] = p.slot_s;
  j["v_min_mps"] = p.v_min_mps;
  j["v_max_mps"] = p.v_max_mps;
  j["speed_levels"] = p.speed_levels;
  j["collision_m"] = p.collision_m;
  j["slots"] = p.slots;
  j["w_sr"] = p.w_sr ? json(*p.w_sr) : json(nullptr);
  j["w_ec"] = p.w_ec ? json(*p.w_ec) : json(nullptr);
  j["p_loc"] = p.p_loc;
  j["p_col"] = p.p_col;
  return j;
}

ModelParams params_from_json(const json& j, const std::string& ptr) {
  ModelParams p;
  ObjectReader r(j, ptr, Nulls::kAbsent);
  r.allow_only({"area_m", "altitude_m", "antennas", "max_power_w", "channel", "propulsion",
                "slot_s", "v_min_mps", "v_max_mps", "speed_levels", "collision_m", "slots", "w_sr",
                "w_ec", "p_loc", "p_col"});
  p.area_m = r.number_or("area_m", p.area_m, {0.0, 1e6, true, false});
  p.altitude_m = r.number_or("altitude_m", p.altitude_m, {0.0, 1e4, true, false});
  p.antennas = static_cast<int>(r.opt_integer("antennas", 1, 64).value_or(p.antennas));
  p.max_power_w = r.number_or("max_power_w", p.max_power_w, kPositive);
  if (const json* c = r.optional("channel")) {
    ObjectReader cr(*c, r.at("channel"), Nulls::kAbsent);
    cr.allow_only({"carrier_hz", "los_a", "los_b", "eta_los_db", "eta_nlos_db", "noise_psd_dbm_hz",
                   "bandwidth_hz"});
    auto& ch = p.channel;
    ch.carrier_hz = cr.number_or("carrier_hz", ch.carrier_hz, kPositive);
    ch.los_a = cr.number_or("los_a", ch.los_a, kPositive);
    ch.los_b = cr.number_or("los_b", ch.los_b, kPositive);
    ch.eta_los_db = cr.number_or("eta_los_db", ch.eta_los_db, kFinite);
    ch.eta_nlos_db = cr.number_or("eta_nlos_db", ch.eta_nlos_db, kFinite);
    ch.noise_psd_dbm_hz =
        cr.number_or("noise_psd_dbm_hz", ch.noise_psd_dbm_hz, {-250.0, 0.0, true, true});
    ch.bandwidth_hz = cr.number_or("bandwidth_hz", ch.bandwidth_hz, kPositive);
  }
  if (const json* q = r.optional("propulsion")) {
    ObjectReader qr(*q, r.at("propulsion"), Nulls::kAbsent);
    qr.allow_only({"d0", "rho", "s", "A", "U_tip", "P0", "P1", "v0"});
    auto& pr = p.propulsion;
    pr.d0 = qr.number_or("d0", pr.d0, kPositive);
    pr.rho = qr.number_or("rho", pr.rho, kPositive);
    pr.s = qr.number_or("s", pr.s, kPositive);
    pr.A = qr.number_or("A", pr.A, kPositive);
    pr.U_tip = qr.number_or("U_tip", pr.U_tip, kPositive);
    pr.P0 = qr.number_or("P0", pr.P0, kNonNegative);
    pr.P1 = qr.number_or("P1", pr.P1, kNonNegative);
    pr.v0 = qr.number_or("v0", pr.v0, kPositive);
  }
  p.slot_s = r.number_or("slot_s", p.slot_s, kPositive);
  p.v_min_mps = r.number_or("v_min_mps", p.v_min_mps, kPositive);
  p.v_max_mps = r.number_or("v_max_mps", p.v_max_mps, {p.v_min_mps, 1e3});
  p.speed_levels = static_cast<int>(r.opt_integer("speed_levels", 2, 64).value_or(p.speed_levels));
  p.collision_m = r.number_or("collision_m", p.collision_m, kNonNegative);
  p.slots = static_cast<int>(r.opt_integer("slots", 1, 100000).value_or(p.slots));
  p.w_sr = r.opt_number("w_sr", kNonNegative);
  p.w_ec = r.opt_number("w_ec", kNonNegative);
  p.p_loc = r.number_or("p_loc", p.p_loc, kNonNegative);
  p.p_col = r.number_or("p_col", p.p_col, kNonNegative);
  return p;
}

std::vector<GroundNode> nodes_from_json(const json& j, const std::string& ptr, double area,
                                        const char* what) {
  read_array(j, ptr, 0, 100000);
  std::vector<GroundNode> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    ObjectReader r(j[i], child_pointer(ptr, i), Nulls::kAbsent);
    r.allow_only({"position_m"});
    out.push_back({read_position(r.required("position_m"), r.at("position_m"), area, 0.0, what)});
  }
  return out;
}

}  // namespace

json scenario_to_json(const Scenario& s) {
  json j;
  j["name"] = s.name;
  j["seed"] = s.seed;
  j["params"] = params_to_json(s.params);
  j["uavs"] = json::array();
  for (const auto& u : s.uavs) {
    json ju = {{"position_m", position(u.position, s.params.altitude_m)},
               {"coverage_m", u.coverage_m},
               {"capacity", u.capacity}};
    if (u.max_power_w) ju["max_power_w"] = *u.max_power_w;
    j["uavs"].push_back(ju);
  }
  j["gts"] = json::array();
  for (const auto& g : s.gts) j["gts"].push_back({{"position_m", position(g.position, 0.0)}});
  j["eves"] = json::array();
  for (const auto& e : s.eves) j["eves"].push_back({{"position_m", position(e.position, 0.0)}});
  return j;
}

Scenario scenario_from_json(const json& j) {
  ObjectReader r(j, "", Nulls::kAbsent);
  r.allow_only({"name", "seed", "params", "uavs", "gts", "eves", "description"});
  Scenario s;
  s.name = r.string("name");
  s.seed = static_cast<std::uint64_t>(r.opt_integer("seed", 0, (1LL << 62)).value_or(0));
  if (const json* p = r.optional("params")) s.params = params_from_json(*p, r.at("params"));
  const double D = s.params.area_m;
  const json& uavs = read_array(r.required("uavs"), r.at("uavs"), 1, 64, true);
  for (std::size_t k = 0; k < uavs.size(); ++k) {
    ObjectReader u(uavs[k], child_pointer(r.at("uavs"), k), Nulls::kAbsent);
    u.allow_only({"position_m", "coverage_m", "capacity", "max_power_w"});
    Uav uav;
    uav.position =
        read_position(u.required("position_m"), u.at("position_m"), D, s.params.altitude_m, "UAV");
    uav.coverage_m = u.number("coverage_m", {0.0, 1e6});
    uav.capacity = static_cast<int>(u.integer("capacity", 0, 2048));
    uav.max_power_w = u.opt_number("max_power_w", kPositive);
    s.uavs.push_back(uav);
  }
  if (const json* g = r.optional("gts")) s.gts = nodes_from_json(*g, r.at("gts"), D, "GT");
  if (const json* e = r.optional("eves")) s.eves = nodes_from_json(*e, r.at("eves"), D, "Eve");
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    throw ApiError(ErrorCode::kInvalidValue, "", e.what());
  }
  return s;
}

Scenario load_scenario_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open scenario file " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return scenario_from_json(parse_json(ss.str()));
}

void save_scenario_file(const Scenario& s, const std::filesystem::path& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write scenario file " + path.string());
  out << scenario_to_json(s).dump(2) << "\n";
}

Scenario resolve_scenario(const std::string& name_or_path, const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_regular_file(name_or_path, ec)) return load_scenario_file(name_or_path);
  const fs::path in_dir = dir / (name_or_path + ".json");
  if (!dir.empty() && fs::is_regular_file(in_dir, ec)) return load_scenario_file(in_dir);
  for (const auto& n : builtin_scenario_names())
    if (n == name_or_path) return make_builtin_scenario(n);
  throw ApiError(ErrorCode::kUnknownScenario, "",
                 "no scenario file or built-in scenario named '" + name_or_path + "'");
}

}  // namespace hetuav::api

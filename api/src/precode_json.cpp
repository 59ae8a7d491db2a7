#include "hetuav/api/precode_json.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "hetuav/api/json_reader.hpp"
#include "hetuav/model/association.hpp"

namespace hetuav::api {
namespace {

constexpr double kBig = std::numeric_limits<double>::max();

struct Position {
  Vec2 xy;
  double z;
};

Position read_position(const json& j, const std::string& ptr, const RequestLimits& L) {
  read_array(j, ptr, 3, 3);
  const Range xy{-L.max_coordinate_m, L.max_coordinate_m};
  const double x = read_number(j[0], child_pointer(ptr, 0), xy);
  const double y = read_number(j[1], child_pointer(ptr, 1), xy);
  const double z = read_number(j[2], child_pointer(ptr, 2), {0.0, L.max_altitude_m});
  return {{x, y}, z};
}

std::complex<double> read_complex(const json& j, const std::string& ptr, const RequestLimits& L) {
  read_array(j, ptr, 2, 2);
  const Range r{-L.max_channel_abs, L.max_channel_abs};
  return {read_number(j[0], child_pointer(ptr, 0), r), read_number(j[1], child_pointer(ptr, 1), r)};
}

}  // namespace

CVec read_vector(const json& j, const std::string& ptr, int M, const RequestLimits& L) {
  if (!j.is_array())
    throw ApiError(ErrorCode::kInvalidType, ptr, ptr + " must be an array of [re, im] pairs");
  if (static_cast<int>(j.size()) != M)
    throw ApiError(ErrorCode::kInvalidDimension, ptr,
                   ptr + " has " + std::to_string(j.size()) +
                       " entries, expected antennas = " + std::to_string(M));
  CVec v(M);
  for (int m = 0; m < M; ++m)
    v[m] = read_complex(j[static_cast<std::size_t>(m)],
                        child_pointer(ptr, static_cast<std::size_t>(m)), L);
  return v;
}

namespace {

// channels.gt[k][i] for every UAV-node pair.
std::vector<std::vector<CVec>> read_channel_list(const json& j, const std::string& ptr, int K,
                                                 int nodes, int M, const RequestLimits& L,
                                                 const char* what) {
  if (!j.is_array())
    throw ApiError(ErrorCode::kInvalidType, ptr, ptr + " must be an array (one list per UAV)");
  if (static_cast<int>(j.size()) != K)
    throw ApiError(ErrorCode::kInvalidDimension, ptr,
                   ptr + " has " + std::to_string(j.size()) + " entries, expected one per UAV (" +
                       std::to_string(K) + ")");
  std::vector<std::vector<CVec>> out(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const std::string pk = child_pointer(ptr, static_cast<std::size_t>(k));
    const json& row = j[static_cast<std::size_t>(k)];
    if (!row.is_array()) throw ApiError(ErrorCode::kInvalidType, pk, pk + " must be an array");
    if (static_cast<int>(row.size()) != nodes)
      throw ApiError(ErrorCode::kInvalidDimension, pk,
                     pk + " has " + std::to_string(row.size()) + " entries, expected one per " +
                         what + " (" + std::to_string(nodes) + ")");
    for (int x = 0; x < nodes; ++x)
      out[static_cast<std::size_t>(k)].push_back(read_vector(
          row[static_cast<std::size_t>(x)], child_pointer(pk, static_cast<std::size_t>(x)), M, L));
  }
  return out;
}

std::vector<Position> read_nodes(const ObjectReader& r, std::string_view key, int max,
                                 const RequestLimits& L) {
  std::vector<Position> out;
  const json* arr = r.optional(key);
  if (!arr) return out;
  const std::string ptr = r.at(key);
  read_array(*arr, ptr, 0, static_cast<std::size_t>(max), true);
  for (std::size_t i = 0; i < arr->size(); ++i) {
    ObjectReader n((*arr)[i], child_pointer(ptr, i));
    n.allow_only({"position_m"});
    out.push_back(read_position(n.required("position_m"), n.at("position_m"), L));
  }
  return out;
}

}  // namespace

json vector_json(const CVec& v) {
  json a = json::array();
  for (Eigen::Index m = 0; m < v.size(); ++m) a.push_back(json::array({v[m].real(), v[m].imag()}));
  return a;
}

namespace {

// Physical ranges (openapi.yaml): the noise power in W (however it is given) and a power
// budget's floor (a budget of 5e-324 W overflowed P / Pmax to infinity).
constexpr double kMinNoiseW = 1e-30;
constexpr double kMaxNoiseW = 1e3;
constexpr double kMinPowerW = 1e-12;

// The noise power in W, from noise_w, noise_dbm, or noise_psd_dbm_hz + bandwidth_hz (which
// are also kept in mp.channel).
double read_noise(const ObjectReader& r, ModelParams& mp) {
  const bool psd = r.has("noise_psd_dbm_hz") || r.has("bandwidth_hz");
  if (r.has("noise_dbm") && r.has("noise_w"))
    throw ApiError(ErrorCode::kInvalidValue, "/noise_w",
                   "give either noise_w or noise_dbm, not both");
  if (r.has("noise_dbm") || r.has("noise_w")) {
    const char* key = r.has("noise_w") ? "noise_w" : "noise_dbm";
    if (psd)
      throw ApiError(
          ErrorCode::kInvalidValue, r.at(key),
          std::string("give either ") + key + " or noise_psd_dbm_hz + bandwidth_hz, not both");
    // noise_dbm's range is noise_w's: 10 log10(1e-30 W / 1 mW) = -270 dBm, 1e3 W = 60 dBm.
    return r.has("noise_w")
               ? r.number("noise_w", {kMinNoiseW, kMaxNoiseW, true, true})
               : std::pow(10.0, (r.number("noise_dbm", {-270.0, 60.0, true, true}) - 30.0) / 10.0);
  }
  mp.channel.noise_psd_dbm_hz =
      r.number_or("noise_psd_dbm_hz", mp.channel.noise_psd_dbm_hz, {-250.0, 0.0, true, true});
  mp.channel.bandwidth_hz =
      r.number_or("bandwidth_hz", mp.channel.bandwidth_hz, {0.0, 1e12, true, false});
  const double noise_w = mp.channel.noise_w();
  // PSD x bandwidth must land in noise_w's range too (a tiny bandwidth underflowed the noise
  // power to 0, or left it so small that every rate overflowed to infinity).
  if (!(noise_w > kMinNoiseW && noise_w < kMaxNoiseW)) {
    const char* key = r.has("bandwidth_hz") ? "bandwidth_hz" : "noise_psd_dbm_hz";
    std::ostringstream msg;
    msg << key << " gives a noise power (noise_psd_dbm_hz + 10 log10 bandwidth_hz) of " << noise_w
        << " W, outside (" << kMinNoiseW << ", " << kMaxNoiseW << ") W";
    throw ApiError(ErrorCode::kOutOfRange, r.at(key), msg.str());
  }
  return noise_w;
}

// The request's entities: UAVs (with their positions and altitudes), GTs and Eves.
struct Entities {
  std::vector<Uav> uavs;
  std::vector<Vec2> positions;
  std::vector<double> altitudes;
  std::vector<Position> gt_pos, eve_pos;
  std::vector<GroundNode> gts, eves;
};

Entities read_entities(const ObjectReader& r, const RequestLimits& L) {
  Entities en;
  const json& uavs =
      read_array(r.required("uavs"), r.at("uavs"), 1, static_cast<std::size_t>(L.max_uavs), true);
  for (std::size_t k = 0; k < uavs.size(); ++k) {
    ObjectReader u(uavs[k], child_pointer(r.at("uavs"), k));
    u.allow_only({"position_m", "coverage_m", "capacity", "max_power_w"});
    const Position p = read_position(u.required("position_m"), u.at("position_m"), L);
    Uav uav;
    uav.position = p.xy;
    uav.coverage_m = u.number("coverage_m", {0.0, 2 * L.max_coordinate_m});
    uav.capacity = static_cast<int>(u.integer("capacity", 0, L.max_gts));
    uav.max_power_w = u.opt_number("max_power_w", {kMinPowerW, L.max_power_w});
    en.uavs.push_back(uav);
    en.positions.push_back(p.xy);
    en.altitudes.push_back(p.z);
  }
  en.gt_pos = read_nodes(r, "gts", L.max_gts, L);
  en.eve_pos = read_nodes(r, "eves", L.max_eves, L);
  for (const auto& g : en.gt_pos) en.gts.push_back({g.xy});
  for (const auto& e : en.eve_pos) en.eves.push_back({e.xy});
  return en;
}

// Channels: given, or generated from positions (UAV height above each node's plane).
ChannelSet read_channels(const ObjectReader& r, const RequestLimits& L, const ModelParams& mp,
                         const Entities& en, bool& channels_given) {
  const int K = static_cast<int>(en.uavs.size());
  const int N = static_cast<int>(en.gt_pos.size()), E = static_cast<int>(en.eve_pos.size());
  const int M = mp.antennas;
  if (const json* c = r.optional("channels")) {
    ObjectReader cr(*c, r.at("channels"));
    cr.allow_only({"gt", "eve"});
    ChannelSet ch;
    ch.gt = read_channel_list(cr.required("gt"), cr.at("gt"), K, N, M, L, "GT");
    ch.eve = E > 0 || cr.has("eve")
                 ? read_channel_list(cr.required("eve"), cr.at("eve"), K, E, M, L, "Eve")
                 : std::vector<std::vector<CVec>>(static_cast<std::size_t>(K));
    channels_given = true;
    if (r.has("channel_seed"))
      throw ApiError(ErrorCode::kInvalidValue, "/channel_seed",
                     "channel_seed only applies when channels are omitted");
    return ch;
  }
  const auto seed =
      static_cast<std::uint64_t>(r.opt_integer("channel_seed", 0, (1LL << 53)).value_or(0));
  for (int k = 0; k < K; ++k) {
    const double altitude = en.altitudes[static_cast<std::size_t>(k)];
    const bool below = std::any_of(en.gt_pos.begin(), en.gt_pos.end(),
                                   [&](const Position& g) { return g.z >= altitude; }) ||
                       std::any_of(en.eve_pos.begin(), en.eve_pos.end(),
                                   [&](const Position& e) { return e.z >= altitude; });
    if (below)
      throw ApiError(ErrorCode::kOutOfRange, "/uavs/" + std::to_string(k) + "/position_m/2",
                     "to generate channels every UAV must fly above every GT and Eve");
  }
  // Node heights are folded into the UAV height when all nodes share one plane (the model
  // puts them on the ground); otherwise the mean node height is used.
  double zbar = 0.0;
  for (const auto& g : en.gt_pos) zbar += g.z;
  for (const auto& e : en.eve_pos) zbar += e.z;
  if (N + E > 0) zbar /= (N + E);
  std::vector<double> heights;
  for (double a : en.altitudes) heights.push_back(a - zbar);
  return generate_channels(mp, en.positions, heights, en.gts, en.eves, seed, 0);
}

// The caller's assignment, checked against coverage and capacities.
std::vector<std::vector<int>> read_assignment(const json& a, const std::string& ptr,
                                              const RequestLimits& L, int K, int N,
                                              const Coverage& gcov, const std::vector<int>& caps) {
  std::vector<std::vector<int>> served;
  read_array(a, ptr, static_cast<std::size_t>(K), static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const std::string pk = child_pointer(ptr, static_cast<std::size_t>(k));
    const json& row =
        read_array(a[static_cast<std::size_t>(k)], pk, 0, static_cast<std::size_t>(L.max_gts));
    std::vector<int> list;
    for (std::size_t x = 0; x < row.size(); ++x)
      list.push_back(
          static_cast<int>(read_integer(row[x], child_pointer(pk, x), 0, N > 0 ? N - 1 : -1)));
    served.push_back(std::move(list));
  }
  if (const auto v = check_assignment(served, gcov, caps)) {
    std::string at = ptr;
    if (v->uav >= 0) at = child_pointer(at, static_cast<std::size_t>(v->uav));
    if (v->slot >= 0) at = child_pointer(at, static_cast<std::size_t>(v->slot));
    throw ApiError(ErrorCode::kInvalidAssignment, at, v->message);
  }
  // Kept in the caller's order: served_gts, `private` and `warm_start.private` of UAV k follow
  // assignment[k] (sorting it here paired a caller's j-th vector with another GT).
  return served;
}

// The problem members shared by /v1/precode and /v1/evaluate (everything but options, warm
// start and precoders).
PrecodingProblem read_problem(const ObjectReader& r, const RequestLimits& L, bool& channels_given) {
  ModelParams mp;
  mp.antennas = static_cast<int>(r.opt_integer("antennas", 1, L.max_antennas).value_or(2));
  mp.max_power_w = r.number_or("max_power_w", mp.max_power_w, {kMinPowerW, L.max_power_w});
  const double noise_w = read_noise(r, mp);
  Entities en = read_entities(r, L);
  ChannelSet ch = read_channels(r, L, mp, en, channels_given);
  // Coverage, association.
  std::vector<double> radii;
  std::vector<int> caps;
  for (const auto& u : en.uavs) {
    radii.push_back(u.coverage_m);
    caps.push_back(u.capacity);
  }
  const Coverage gcov = coverage(en.positions, radii, en.gts);
  const int K = static_cast<int>(en.uavs.size()), N = static_cast<int>(en.gts.size());
  const json* assignment = r.optional("assignment");
  std::vector<std::vector<int>> served =
      assignment ? read_assignment(*assignment, r.at("assignment"), L, K, N, gcov, caps)
                 : greedy_association(gcov, caps, ch).served;
  PrecodingProblem problem =
      make_problem(mp, en.uavs, en.positions, en.gts, en.eves, std::move(ch), std::move(served));
  problem.noise_w = noise_w;
  problem.geometry.uav_altitude_m = en.altitudes;
  return problem;
}

}  // namespace

PrecodeRequest parse_precode_request(const json& j, const RequestLimits& L) {
  ObjectReader r(j, "");
  r.allow_only({"antennas", "max_power_w", "noise_psd_dbm_hz", "bandwidth_hz", "noise_dbm",
                "noise_w", "uavs", "gts", "eves", "channels", "channel_seed", "assignment",
                "warm_start", "options"});
  PrecodeRequest req;
  req.problem = read_problem(r, L, req.channels_given);

  // Options.
  if (const json* o = r.optional("options")) {
    ObjectReader orr(*o, r.at("options"));
    orr.allow_only({"method", "max_iterations", "tolerance", "deadline_ms"});
    if (auto m = orr.opt_string("method")) {
      if (*m != "s2dc" && *m != "mrt" && *m != "zf" && *m != "direct")
        throw ApiError(ErrorCode::kInvalidValue, orr.at("method"),
                       "unknown method '" + *m + "' (available: s2dc, mrt, zf, direct)");
      req.method = *m;
    }
    req.options.max_iterations =
        static_cast<int>(orr.opt_integer("max_iterations", 1, L.max_iterations).value_or(30));
    req.options.tolerance = orr.number_or("tolerance", 1e-4, {0.0, 1.0, true, true});
    req.options.deadline_ms = orr.opt_number("deadline_ms", {0.0, L.max_deadline_ms, true, false});
  }
  // The optimising methods cannot stop inside a convex step, whose memory and time grow with
  // its size: bounded here so that a request returns within its deadline plus about a second.
  if (req.method == "s2dc" || req.method == "direct") {
    const int M = req.problem.antennas;
    const double size = convex_step_size(req.problem);
    const double cap = M == 2 ? L.max_convex_step_m2 : L.max_convex_step;
    if (size > cap) {
      std::ostringstream msg;
      msg << "method " << req.method << ": a convex step of this problem has size " << size
          << " (served GTs and Eve links x the streams each hears x M^2, plus M^4 per stream), "
          << "above the limit " << cap << " for M " << (M == 2 ? "= 2" : "!= 2")
          << "; serve fewer GTs (assignment), use fewer antennas, or use mrt or zf";
      throw ApiError(ErrorCode::kTooMany, "/options/method", msg.str());
    }
  }
  // Warm start: the shapes of the response's uavs, against the assignment in force.
  if (const json* w = r.optional("warm_start")) {
    ObjectReader wr(*w, r.at("warm_start"));
    wr.allow_only({"uavs"});
    req.warm_start = parse_precoders(wr.required("uavs"), wr.at("uavs"), req.problem, L);
  }
  return req;
}

Precoders parse_precoders(const json& j, const std::string& ptr, const PrecodingProblem& problem,
                          const RequestLimits& L) {
  const int K = problem.uavs(), M = problem.antennas;
  read_array(j, ptr, static_cast<std::size_t>(K), static_cast<std::size_t>(K));
  Precoders out(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    ObjectReader u(j[uk], child_pointer(ptr, uk));
    u.allow_only({"common", "private", "served_gts", "eves", "power_w", "common_secrecy_bps_hz"});
    out[uk].common = read_vector(u.required("common"), u.at("common"), M, L);
    const std::size_t n = problem.served[uk].size();
    const json& priv = u.required("private");
    if (!priv.is_array())
      throw ApiError(ErrorCode::kInvalidType, u.at("private"),
                     u.at("private") + " must be an array");
    if (priv.size() != n)
      throw ApiError(ErrorCode::kInvalidDimension, u.at("private"),
                     u.at("private") + " has " + std::to_string(priv.size()) +
                         " streams, expected one per served GT (" + std::to_string(n) + ")");
    for (std::size_t s = 0; s < n; ++s)
      out[uk].priv.push_back(read_vector(priv[s], child_pointer(u.at("private"), s), M, L));
    // The response's own members, when a client sends them back. served_gts says which GT each
    // private vector is for: it must name the GTs the UAV serves here (in any order; the vectors
    // are taken in its order); eves must be the Eves in its coverage; the numbers are outputs
    // (read for their type and range, not used).
    if (const json* sg = u.optional("served_gts")) {
      const std::string sp = u.at("served_gts");
      const json& arr = read_array(*sg, sp, n, n);
      std::vector<int> given;
      for (std::size_t x = 0; x < arr.size(); ++x)
        given.push_back(static_cast<int>(
            read_integer(arr[x], child_pointer(sp, x), 0, std::max(0, problem.gts() - 1))));
      std::vector<CVec> reordered(n);
      for (std::size_t x = 0; x < n; ++x) {
        const auto& served = problem.served[uk];
        const auto at = std::find(served.begin(), served.end(), given[x]);
        if (at == served.end() || std::count(given.begin(), given.end(), given[x]) != 1)
          throw ApiError(ErrorCode::kInvalidAssignment, child_pointer(sp, x),
                         "GT " + std::to_string(given[x]) + " at " + child_pointer(sp, x) +
                             " is not one of the GTs UAV " + std::to_string(k) +
                             " serves here, once each: " + json(served).dump());
        reordered[static_cast<std::size_t>(at - served.begin())] = out[uk].priv[x];
      }
      out[uk].priv = std::move(reordered);
    }
    if (const json* ev = u.optional("eves")) {
      const std::string ep = u.at("eves");
      const std::vector<int> expected = problem.eves_of(k);
      const json& arr = read_array(*ev, ep, 0, problem.channels.eve[uk].size());
      std::vector<int> given;
      for (std::size_t x = 0; x < arr.size(); ++x)
        given.push_back(static_cast<int>(
            read_integer(arr[x], child_pointer(ep, x), 0, std::numeric_limits<int>::max())));
      std::sort(given.begin(), given.end());
      if (given != expected)
        throw ApiError(ErrorCode::kInvalidValue, ep,
                       ep + " = " + json(given).dump() + " differs from the Eves in UAV " +
                           std::to_string(k) + "'s coverage here: " + json(expected).dump());
    }
    u.opt_number("power_w", {0.0, std::numeric_limits<double>::max()});
    u.opt_number("common_secrecy_bps_hz");
  }
  return out;
}

namespace {

// The members precode and evaluate responses share: F, per-UAV precoders and use, per-GT rates.
void write_evaluation(const PrecodingProblem& p, const Precoders& precoders, const Evaluation& ev,
                      json& out) {
  out["objective_bps_hz"] = ev.objective;
  out["uavs"] = json::array();
  for (int k = 0; k < p.uavs(); ++k) {
    const auto uk = static_cast<std::size_t>(k);
    json u;
    u["served_gts"] = p.served[uk];
    u["eves"] = p.eves_of(k);
    u["power_w"] = ev.uavs[uk].power_w;
    u["common"] = vector_json(precoders[uk].common);
    u["private"] = json::array();
    for (const auto& v : precoders[uk].priv) u["private"].push_back(vector_json(v));
    u["common_secrecy_bps_hz"] = ev.uavs[uk].common_secrecy;
    out["uavs"].push_back(u);
  }
  out["gts"] = json::array();
  for (const auto& g : ev.gts) {
    json jg;
    jg["uav"] = g.uav >= 0 ? json(g.uav) : json(nullptr);
    jg["common_rate_bps_hz"] = g.common_rate;
    jg["private_rate_bps_hz"] = g.private_rate;
    jg["secrecy_rate_bps_hz"] = g.secrecy;
    out["gts"].push_back(jg);
  }
}

}  // namespace

EvaluateRequest parse_evaluate_request(const json& j, const RequestLimits& L) {
  ObjectReader r(j, "");
  r.allow_only({"antennas", "max_power_w", "noise_psd_dbm_hz", "bandwidth_hz", "noise_dbm",
                "noise_w", "uavs", "gts", "eves", "channels", "channel_seed", "assignment",
                "precoders"});
  EvaluateRequest req;
  req.problem = read_problem(r, L, req.channels_given);
  req.precoders = parse_precoders(r.required("precoders"), r.at("precoders"), req.problem, L);
  return req;
}

json evaluate_response(const EvaluateRequest& req) {
  const Evaluation ev = evaluate(req.problem, req.precoders);
  json out;
  write_evaluation(req.problem, req.precoders, ev, out);
  out["sum_secrecy_bps_hz"] = ev.sum_secrecy;
  out["served"] = ev.served;
  out["power_violation"] = ev.power_violation;
  out["common_violation_bps_hz"] = ev.common_violation;
  out["feasible"] = ev.power_violation <= 1e-9 && ev.common_constraint_ok();
  out["channels_generated"] = !req.channels_given;
  return out;
}

json precode_response(const PrecodeRequest& req, const PrecodeReport& rep) {
  json out;
  out["status"] = std::string(to_string(rep.status));
  out["method"] = rep.method;
  out["message"] = rep.message;
  write_evaluation(req.problem, rep.precoders, rep.evaluation, out);
  out["solver"] = {{"iterations", rep.iterations},
                   {"rank_one_residual", rep.rank_one_residual},
                   {"solve_ms", rep.solve_ms},
                   {"trace", rep.trace}};
  out["channels_generated"] = !req.channels_given;
  return out;
}

json problem_json(const ApiError& e) {
  const ErrorInfo& info = error_info(e.code());
  json j = {{"type", error_type_uri(e.code())},
            {"title", std::string(info.title)},
            {"status", info.status},
            {"code", std::string(info.code)},
            {"detail", e.detail()}};
  if (!e.pointer().empty()) j["pointer"] = e.pointer();
  return j;
}

}  // namespace hetuav::api

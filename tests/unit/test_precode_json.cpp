// The /v1/precode JSON mapping: a valid request round-trips through the solver and every bad
// input gets its own error code and JSON pointer.
#include <gtest/gtest.h>

#include <sstream>

#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/precode_json.hpp"
#include "hetuav/cli/commands.hpp"

namespace {

using hetuav::api::ApiError;
using hetuav::api::ErrorCode;
using nlohmann::json;

// A request with every optional member: given channels, assignment, warm start, options.
json example() {
  return json::parse(R"({
    "antennas": 2, "max_power_w": 35.0, "noise_psd_dbm_hz": -170.0, "bandwidth_hz": 1.0e6,
    "uavs": [{"position_m": [175, 175, 100], "coverage_m": 50, "capacity": 5}],
    "gts":  [{"position_m": [160, 170, 0]}],
    "eves": [{"position_m": [300, 20, 0]}],
    "channels": {"gt": [[[[1e-5, 2e-6], [3e-6, -1e-6]]]], "eve": [[[[1e-7, 0], [0, 1e-7]]]]},
    "assignment": [[0]],
    "warm_start": {"uavs": [{"common": [[0, 0], [0, 0]], "private": [[[1, 0], [0, 0]]]}]},
    "options": {"method": "s2dc", "max_iterations": 30, "tolerance": 1e-4, "deadline_ms": 2000}
  })");
}

// Two UAVs, three GTs, channels generated from positions.
json generated() {
  return json::parse(R"({
    "uavs": [{"position_m": [100, 100, 100], "coverage_m": 60, "capacity": 2},
             {"position_m": [160, 100, 100], "coverage_m": 60, "capacity": 1}],
    "gts":  [{"position_m": [110, 100, 0]}, {"position_m": [90, 120, 0]}, {"position_m": [170, 90, 0]}],
    "eves": [{"position_m": [130, 100, 0]}],
    "channel_seed": 4,
    "options": {"method": "mrt"}
  })");
}

TEST(PrecodeJson, ExampleRequestParses) {
  const auto req = hetuav::api::parse_precode_request(example());
  EXPECT_EQ(req.problem.antennas, 2);
  EXPECT_NEAR(req.problem.noise_w, 1e-14, 1e-26);
  EXPECT_EQ(req.problem.served, std::vector<std::vector<int>>{{0}});
  EXPECT_TRUE(req.channels_given);
  ASSERT_TRUE(req.warm_start);
  EXPECT_EQ((*req.warm_start)[0].priv[0][0], std::complex<double>(1, 0));
  EXPECT_EQ(req.problem.eves_of(0), std::vector<int>{});  // Eve 290 m away: outside 50 m
  EXPECT_EQ(req.options.deadline_ms, 2000.0);
}

TEST(PrecodeJson, GeneratedChannelsAndGreedyAssignment) {
  const auto req = hetuav::api::parse_precode_request(generated());
  EXPECT_FALSE(req.channels_given);
  EXPECT_EQ(req.problem.served_count(), 3);
  EXPECT_EQ(req.problem.eves_of(0), std::vector<int>{0});
  EXPECT_EQ(req.problem.eves_of(1), std::vector<int>{0});
  // Channels are keyed by the seed: the same request gives the same channels.
  const auto again = hetuav::api::parse_precode_request(generated());
  EXPECT_EQ(req.problem.channels.gt[1][2], again.problem.channels.gt[1][2]);
}

// assignment[k] keeps the caller's order: the j-th private vector belongs to assignment[k][j],
// in the problem, in /v1/evaluate's rates and in the response's served_gts.
TEST(PrecodeJson, AssignmentOrderIsTheOrderOfThePrivateVectors) {
  json base = generated();
  base.erase("options");
  base["precoders"] = json::parse(R"([
    {"common": [[0.5, 0], [0, 0]], "private": [[[3, 0], [0, 1]], [[1, 0], [0, -2]]]},
    {"common": [[0, 0], [0, 0]], "private": [[[2, 0], [1, 0]]]}])");
  json ascending = base, reversed = base;
  ascending["assignment"] = json::parse("[[0, 1], [2]]");
  reversed["assignment"] = json::parse("[[1, 0], [2]]");
  // The same vectors listed the other way round: GT 0 gets what GT 1 got.
  std::swap(reversed["precoders"][0]["private"][0], reversed["precoders"][0]["private"][1]);
  const auto a = hetuav::api::parse_evaluate_request(ascending);
  const auto r = hetuav::api::parse_evaluate_request(reversed);
  EXPECT_EQ(r.problem.served[0], (std::vector<int>{1, 0}));
  const json ja = hetuav::api::evaluate_response(a);
  const json jr = hetuav::api::evaluate_response(r);
  EXPECT_EQ(jr["uavs"][0]["served_gts"], json::parse("[1, 0]"));
  ASSERT_EQ(ja["gts"].size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const double pa = ja["gts"][i]["private_rate_bps_hz"].get<double>();
    EXPECT_GT(pa, 0.0) << i;
    EXPECT_NEAR(jr["gts"][i]["private_rate_bps_hz"].get<double>(), pa, 1e-9 * pa) << i;
    EXPECT_NEAR(jr["gts"][i]["secrecy_rate_bps_hz"].get<double>(),
                ja["gts"][i]["secrecy_rate_bps_hz"].get<double>(), 1e-9)
        << i;
  }
  EXPECT_NEAR(jr["objective_bps_hz"].get<double>(), ja["objective_bps_hz"].get<double>(), 1e-9);
  // Without the swap the reversed assignment pairs the vectors with the other GTs.
  json unswapped = reversed;
  unswapped["precoders"] = base["precoders"];
  const json ju = hetuav::api::evaluate_response(hetuav::api::parse_evaluate_request(unswapped));
  EXPECT_GT(std::abs(ju["gts"][0]["private_rate_bps_hz"].get<double>() -
                     ja["gts"][0]["private_rate_bps_hz"].get<double>()),
            1e-3);
}

// A precoder sent back with the response's own members: served_gts orders the private vectors
// (any order of the GTs the UAV serves), eves must be its coverage's, the numbers are checked.
TEST(PrecodeJson, EvaluatedPrecodersMayCarryTheResponseMembers) {
  json base = generated();
  base.erase("options");
  base["assignment"] = json::parse("[[0, 1], [2]]");
  base["precoders"] = json::parse(R"([
    {"common": [[0.5, 0], [0, 0]], "private": [[[3, 0], [0, 1]], [[1, 0], [0, -2]]]},
    {"common": [[0, 0], [0, 0]], "private": [[[2, 0], [1, 0]]]}])");
  const json plain = hetuav::api::evaluate_response(hetuav::api::parse_evaluate_request(base));
  // The response's uavs as they are (served_gts, eves, power_w, common_secrecy_bps_hz).
  json echoed = base;
  echoed["precoders"] = plain["uavs"];
  const json je = hetuav::api::evaluate_response(hetuav::api::parse_evaluate_request(echoed));
  EXPECT_NEAR(je["objective_bps_hz"].get<double>(), plain["objective_bps_hz"].get<double>(), 1e-12);
  // served_gts reversed with the vectors reversed: the same precoder, the same rates.
  json reversed = echoed;
  auto& u0 = reversed["precoders"][0];
  std::swap(u0["private"][0], u0["private"][1]);
  u0["served_gts"] = json::parse("[1, 0]");
  const json jr = hetuav::api::evaluate_response(hetuav::api::parse_evaluate_request(reversed));
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(jr["gts"][i]["secrecy_rate_bps_hz"].get<double>(),
                plain["gts"][i]["secrecy_rate_bps_hz"].get<double>(), 1e-9)
        << i;
  // Members that contradict the problem are errors with their pointer.
  struct Bad {
    std::function<void(json&)> mutate;
    ErrorCode code;
    const char* pointer;
  };
  const std::vector<Bad> bad = {
      {[](json& p) { p[0]["served_gts"] = json::parse("[0, 2]"); }, ErrorCode::kInvalidAssignment,
       "/precoders/0/served_gts/1"},
      {[](json& p) { p[0]["served_gts"] = json::parse("[0, 0]"); }, ErrorCode::kInvalidAssignment,
       "/precoders/0/served_gts/0"},
      {[](json& p) { p[0]["served_gts"] = json::parse("[0, 7]"); }, ErrorCode::kOutOfRange,
       "/precoders/0/served_gts/1"},
      {[](json& p) { p[0]["served_gts"] = json::parse("[0]"); }, ErrorCode::kInvalidDimension,
       "/precoders/0/served_gts"},
      {[](json& p) { p[1]["eves"] = json::array(); }, ErrorCode::kInvalidValue,
       "/precoders/1/eves"},
      {[](json& p) { p[0]["power_w"] = -1.0; }, ErrorCode::kOutOfRange, "/precoders/0/power_w"},
      {[](json& p) { p[0]["common_secrecy_bps_hz"] = "x"; }, ErrorCode::kInvalidType,
       "/precoders/0/common_secrecy_bps_hz"},
  };
  for (std::size_t c = 0; c < bad.size(); ++c) {
    json j = echoed;
    bad[c].mutate(j["precoders"]);
    try {
      hetuav::api::parse_evaluate_request(j);
      ADD_FAILURE() << "case " << c << " accepted";
    } catch (const ApiError& e) {
      EXPECT_EQ(e.code(), bad[c].code) << "case " << c << ": " << e.what();
      EXPECT_EQ(e.pointer(), bad[c].pointer) << "case " << c;
    }
  }
}

// convex_step_size by hand on generated(): UAV 0 (3 streams) covers GTs 0, 1 and the Eve, UAV 1
// (2 streams) covers GTs 0, 2 and the Eve. Rows x streams heard: GT 0 3 x 5, GT 1 3 x 3, GT 2
// 3 x 2, the Eve for UAV 0 (2 + 2) x 5 and for UAV 1 (2 + 1) x 5: 65 terms, x M^2 = 260, plus
// 5 streams x M^4 = 80.
TEST(PrecodeJson, ConvexStepSizeCountsRowsTimesStreamsHeard) {
  json j = generated();
  j["assignment"] = json::parse("[[0, 1], [2]]");
  const auto req = hetuav::api::parse_precode_request(j);
  EXPECT_DOUBLE_EQ(hetuav::convex_step_size(req.problem), 340.0);
}

// A problem whose convex step is too large for the optimising methods is refused before it is
// solved (such requests held a solver worker for minutes); the closed-form methods still run.
TEST(PrecodeJson, OptimisingMethodsRefuseOversizedSteps) {
  json j = json::object();
  j["antennas"] = 8;
  j["uavs"] = json::array();
  j["gts"] = json::array();
  j["eves"] = json::array();
  for (int k = 0; k < 6; ++k)
    j["uavs"].push_back(
        {{"position_m", {100 + 20 * k, 100, 100}}, {"coverage_m", 80}, {"capacity", 30}});
  for (int i = 0; i < 180; ++i)
    j["gts"].push_back({{"position_m", {60 + i % 150, 60 + i % 80, 0}}});
  for (int e = 0; e < 24; ++e) j["eves"].push_back({{"position_m", {70 + 5 * e, 110, 0}}});
  j["channel_seed"] = 1;
  for (const char* method : {"s2dc", "direct"}) {
    j["options"] = {{"method", method}};
    try {
      hetuav::api::parse_precode_request(j);
      ADD_FAILURE() << method << " accepted";
    } catch (const ApiError& e) {
      EXPECT_EQ(e.code(), ErrorCode::kTooMany) << e.what();
      EXPECT_EQ(e.pointer(), "/options/method");
    }
  }
  j["options"] = {{"method", "mrt"}};
  const auto req = hetuav::api::parse_precode_request(j);
  EXPECT_GT(hetuav::convex_step_size(req.problem), hetuav::api::RequestLimits{}.max_convex_step);
  // With the limit raised the same request is accepted.
  hetuav::api::RequestLimits wide;
  wide.max_convex_step = 1e12;
  j["options"] = {{"method", "s2dc"}};
  EXPECT_NO_THROW(hetuav::api::parse_precode_request(j, wide));
}

// Integral doubles past 2^53 are not exact integers: invalid_type inside an integer field's
// range (channel_seed: [0, 2^53]), out_of_range outside it.
TEST(PrecodeJson, LargeIntegralDoublesInIntegerFields) {
  for (const auto& [value, code] : std::vector<std::pair<double, ErrorCode>>{
           {9.004e15, ErrorCode::kInvalidType}, {1e16, ErrorCode::kOutOfRange}}) {
    json j = generated();
    j["channel_seed"] = value;
    try {
      hetuav::api::parse_precode_request(j);
      ADD_FAILURE() << value << " accepted";
    } catch (const ApiError& e) {
      EXPECT_EQ(e.code(), code) << value << ": " << e.what();
      EXPECT_EQ(e.pointer(), "/channel_seed");
    }
  }
}

TEST(PrecodeJson, CliAnswersWithTheResponseShape) {
  std::ostringstream out;
  ASSERT_EQ(hetuav::cli::run_precode(generated().dump(), out), 0);
  const json r = json::parse(out.str());
  EXPECT_EQ(r["status"], "converged");
  EXPECT_EQ(r["method"], "mrt");
  ASSERT_EQ(r["uavs"].size(), 2u);
  EXPECT_EQ(r["uavs"][0]["private"].size(), r["uavs"][0]["served_gts"].size());
  EXPECT_EQ(r["gts"].size(), 3u);
  EXPECT_TRUE(r["objective_bps_hz"].is_number());
  EXPECT_LE(r["uavs"][0]["power_w"].get<double>(), 35.0 + 1e-9);
  // The returned precoders evaluate to the returned objective (same evaluator).
  const auto req = hetuav::api::parse_precode_request(generated());
  const auto pc = hetuav::api::parse_precoders(r["uavs"], "/uavs", req.problem, {});
  EXPECT_NEAR(hetuav::evaluate(req.problem, pc).objective, r["objective_bps_hz"].get<double>(),
              1e-9);
}

struct BadCase {
  const char* name;
  std::function<void(json&)> mutate;
  ErrorCode code;
  const char* pointer;
};

TEST(PrecodeJson, EveryBadInputHasItsCodeAndPointer) {
  const std::vector<BadCase> cases = {
      {"channel vector too short",
       [](json& j) {
         j["channels"]["gt"][0][0] = json::array({{1e-5, 0}});
       },
       ErrorCode::kInvalidDimension, "/channels/gt/0/0"},
      {"channel list per UAV missing", [](json& j) { j["channels"]["gt"] = json::array(); },
       ErrorCode::kInvalidDimension, "/channels/gt"},
      {"complex not a pair", [](json& j) { j["channels"]["eve"][0][0][1] = json::array({1.0}); },
       ErrorCode::kInvalidDimension, "/channels/eve/0/0/1"},
      {"channel entry not a number", [](json& j) { j["channels"]["gt"][0][0][0][0] = "x"; },
       ErrorCode::kInvalidType, "/channels/gt/0/0/0/0"},
      {"antennas out of range", [](json& j) { j["antennas"] = 65; }, ErrorCode::kOutOfRange,
       "/antennas"},
      {"antennas fractional", [](json& j) { j["antennas"] = 2.5; }, ErrorCode::kInvalidType,
       "/antennas"},
      {"power not positive", [](json& j) { j["max_power_w"] = 0; }, ErrorCode::kOutOfRange,
       "/max_power_w"},
      {"per-UAV power negative", [](json& j) { j["uavs"][0]["max_power_w"] = -1; },
       ErrorCode::kOutOfRange, "/uavs/0/max_power_w"},
      // Budgets and noise powers whose ratios overflow (P / Pmax, SNR) are out of range.
      {"power denormal", [](json& j) { j["max_power_w"] = 5e-324; }, ErrorCode::kOutOfRange,
       "/max_power_w"},
      {"per-UAV power below a picowatt", [](json& j) { j["uavs"][0]["max_power_w"] = 1e-300; },
       ErrorCode::kOutOfRange, "/uavs/0/max_power_w"},
      {"bandwidth underflowing the noise power", [](json& j) { j["bandwidth_hz"] = 1e-320; },
       ErrorCode::kOutOfRange, "/bandwidth_hz"},
      {"bandwidth making the noise power tiny", [](json& j) { j["bandwidth_hz"] = 1e-280; },
       ErrorCode::kOutOfRange, "/bandwidth_hz"},
      {"PSD and bandwidth out of the noise range",
       [](json& j) {
         j.erase("bandwidth_hz");
         j["noise_psd_dbm_hz"] = -249.0;
         j["bandwidth_hz"] = 1e-3;
       },
       ErrorCode::kOutOfRange, "/bandwidth_hz"},
      {"noise_dbm below noise_w's range",
       [](json& j) {
         j.erase("noise_psd_dbm_hz");
         j.erase("bandwidth_hz");
         j["noise_dbm"] = -300.0;
       },
       ErrorCode::kOutOfRange, "/noise_dbm"},
      {"null for an optional member", [](json& j) { j["antennas"] = nullptr; },
       ErrorCode::kInvalidType, "/antennas"},
      {"null for an option", [](json& j) { j["options"]["method"] = nullptr; },
       ErrorCode::kInvalidType, "/options/method"},
      {"null for a required member", [](json& j) { j["uavs"] = nullptr; }, ErrorCode::kInvalidType,
       "/uavs"},
      {"integer beyond 64 bits",
       [](json& j) { j["options"]["max_iterations"] = 1.8446744073709552e19; },
       ErrorCode::kOutOfRange, "/options/max_iterations"},
      {"capacity negative", [](json& j) { j["uavs"][0]["capacity"] = -1; }, ErrorCode::kOutOfRange,
       "/uavs/0/capacity"},
      {"position outside the box", [](json& j) { j["gts"][0]["position_m"][0] = 1e9; },
       ErrorCode::kOutOfRange, "/gts/0/position_m/0"},
      {"position with two entries",
       [](json& j) {
         j["eves"][0]["position_m"] = {1, 2};
       },
       ErrorCode::kInvalidDimension, "/eves/0/position_m"},
      {"unknown top-level field", [](json& j) { j["chanels"] = 1; }, ErrorCode::kUnknownField,
       "/chanels"},
      {"unknown UAV field", [](json& j) { j["uavs"][0]["coverage"] = 1; }, ErrorCode::kUnknownField,
       "/uavs/0/coverage"},
      {"missing uavs", [](json& j) { j.erase("uavs"); }, ErrorCode::kMissingField, "/uavs"},
      {"no UAV", [](json& j) { j["uavs"] = json::array(); }, ErrorCode::kInvalidDimension, "/uavs"},
      {"too many UAVs",
       [](json& j) {
         j["uavs"] = json::array();
         for (int k = 0; k < 65; ++k)
           j["uavs"].push_back(j["uavs"].size() ? j["uavs"][0] : json::object());
       },
       ErrorCode::kTooMany, "/uavs"},
      {"assignment outside coverage",
       [](json& j) {
         j["gts"][0]["position_m"] = {300, 300, 0};
       },
       ErrorCode::kInvalidAssignment, "/assignment/0/0"},
      {"assignment over capacity", [](json& j) { j["uavs"][0]["capacity"] = 0; },
       ErrorCode::kInvalidAssignment, "/assignment/0"},
      {"assignment index out of range", [](json& j) { j["assignment"][0][0] = 3; },
       ErrorCode::kOutOfRange, "/assignment/0/0"},
      {"assignment wrong length", [](json& j) { j["assignment"] = json::array(); },
       ErrorCode::kInvalidDimension, "/assignment"},
      {"both noise forms", [](json& j) { j["noise_dbm"] = -110; }, ErrorCode::kInvalidValue,
       "/noise_dbm"},
      {"unknown method", [](json& j) { j["options"]["method"] = "sdp"; }, ErrorCode::kInvalidValue,
       "/options/method"},
      {"tolerance out of range", [](json& j) { j["options"]["tolerance"] = 0; },
       ErrorCode::kOutOfRange, "/options/tolerance"},
      {"deadline not positive", [](json& j) { j["options"]["deadline_ms"] = -5; },
       ErrorCode::kOutOfRange, "/options/deadline_ms"},
      {"iterations zero", [](json& j) { j["options"]["max_iterations"] = 0; },
       ErrorCode::kOutOfRange, "/options/max_iterations"},
      {"warm start stream count",
       [](json& j) { j["warm_start"]["uavs"][0]["private"] = json::array(); },
       ErrorCode::kInvalidDimension, "/warm_start/uavs/0/private"},
      {"warm start antennas",
       [](json& j) {
         j["warm_start"]["uavs"][0]["common"] = json::array({{0, 0}});
       },
       ErrorCode::kInvalidDimension, "/warm_start/uavs/0/common"},
      {"channel_seed with channels", [](json& j) { j["channel_seed"] = 3; },
       ErrorCode::kInvalidValue, "/channel_seed"},
      {"body not an object", [](json& j) { j = json::array(); }, ErrorCode::kInvalidType, ""},
  };
  for (const auto& c : cases) {
    json j = example();
    c.mutate(j);
    try {
      hetuav::api::parse_precode_request(j);
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const ApiError& e) {
      EXPECT_EQ(hetuav::api::error_info(e.code()).code, hetuav::api::error_info(c.code).code)
          << c.name << ": " << e.what();
      EXPECT_EQ(e.pointer(), c.pointer) << c.name << ": " << e.what();
      EXPECT_EQ(e.status(), 400) << c.name;
    }
  }
}

TEST(PrecodeJson, UavBelowNodesCannotGenerateChannels) {
  json j = generated();
  j["uavs"][1]["position_m"][2] = 0;
  try {
    hetuav::api::parse_precode_request(j);
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kOutOfRange);
    EXPECT_EQ(e.pointer(), "/uavs/1/position_m/2");
  }
}

TEST(PrecodeJson, ProblemBodyIsRfc9457) {
  std::ostringstream out;
  EXPECT_EQ(hetuav::cli::run_precode("{not json", out), 2);
  const json p = json::parse(out.str());
  EXPECT_EQ(p["status"], 400);
  EXPECT_EQ(p["code"], "invalid_json");
  EXPECT_EQ(p["type"], "https://hetuav.dev/errors/invalid-json");
  EXPECT_TRUE(p["title"].is_string());
  EXPECT_TRUE(p["detail"].is_string());
  // A NUL inside a key does not cut the detail short (it was built through a C string).
  json j = example();
  j[std::string("a\0b", 3)] = 1;
  try {
    hetuav::api::parse_precode_request(j);
    ADD_FAILURE() << "accepted";
  } catch (const ApiError& e) {
    const json q = hetuav::api::problem_json(e);
    EXPECT_EQ(q["pointer"], std::string("/a\0b", 4));
    EXPECT_NE(q["detail"].get<std::string>().find("check the spelling"), std::string::npos)
        << q["detail"];
  }
}

}  // namespace

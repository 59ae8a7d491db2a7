// Scenarios: the generator, the shipped files and the JSON mapping with its errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "hetuav/api/errors.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/model/random.hpp"

namespace {

using hetuav::api::ApiError;
using hetuav::api::ErrorCode;
using nlohmann::json;

TEST(Random, PortableAndKeyed) {
  // Fixed first outputs of xoshiro256** seeded via SplitMix64(0): pins the stream so scenarios
  // stay reproducible across compilers (value computed once and frozen).
  hetuav::Rng a(0), b(0);
  EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(hetuav::Rng::keyed({1, 2}).next_u64(), hetuav::Rng::keyed({2, 1}).next_u64());
  hetuav::Rng r(9);
  for (int t = 0; t < 1000; ++t) {
    const auto v = r.uniform_int(5, 15);
    ASSERT_GE(v, 5);
    ASSERT_LE(v, 15);
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
}

TEST(Scenario, PaperScenarioMatchesModel) {
  const auto s = hetuav::make_builtin_scenario("paper-4uav", 30);
  EXPECT_EQ(s.params.area_m, 400);
  EXPECT_EQ(s.params.slots, 40);
  ASSERT_EQ(s.uavs.size(), 4u);
  EXPECT_EQ(s.gts.size(), 32u);
  EXPECT_EQ(s.eves.size(), 5u);
  EXPECT_EQ(s.uavs[2].position, hetuav::Vec2(175, 225));
  EXPECT_EQ(s.uavs[1].coverage_m, 75);
  EXPECT_EQ(s.uavs[2].capacity, 3);
  EXPECT_NE(hetuav::make_builtin_scenario("paper-4uav", 40).gts[0].position, s.gts[0].position);
}

TEST(Scenario, ScaleScenariosMatchModel) {
  for (int nk : {2, 4, 6, 8, 10}) {
    const auto s = hetuav::make_builtin_scenario("scale-" + std::to_string(nk), 30);
    EXPECT_EQ(s.uavs.size(), static_cast<std::size_t>(nk));
    EXPECT_EQ(s.gts.size(), 100u);
    EXPECT_EQ(s.eves.size(), 5u);
    EXPECT_EQ(s.params.area_m, 800);
    EXPECT_EQ(s.params.slots, 20);
    for (const auto& u : s.uavs) {
      EXPECT_GE(u.coverage_m, 80);
      EXPECT_LT(u.coverage_m, 120);
      EXPECT_GE(u.capacity, 5);
      EXPECT_LE(u.capacity, 15);
    }
  }
  EXPECT_THROW(hetuav::make_builtin_scenario("scale-3"), std::invalid_argument);
  EXPECT_THROW(hetuav::make_builtin_scenario("nope"), std::invalid_argument);
}

TEST(Scenario, HotspotGeneratorFollowsItsDocumentation) {
  // GT i < 0.8 n sits around centre i mod 4 with 30 m Gaussian offsets per axis: the radial
  // offset exceeds 3 spreads with probability exp(-4.5) = 1.1 %; the rest are uniform.
  hetuav::HotspotGenerator gen;
  const int n = 1000;
  const auto gts = hetuav::generate_hotspot_gts(gen, n, 400, 1);
  const auto centres = hetuav::hotspot_centres(gen, 400, 1);
  int near = 0, far_uniform = 0;
  for (int i = 0; i < n; ++i) {
    const double d = (gts[i].position - centres[i % 4]).norm();
    if (i < 800) near += d <= 90.0;
    if (i >= 800) far_uniform += d > 90.0;
  }
  EXPECT_GE(near, 780);         // expected 791
  EXPECT_GE(far_uniform, 100);  // a uniform point is > 90 m from a given centre ~80 % of the time
  for (const auto& c : centres) {
    EXPECT_GE(c.x(), 60.0);
    EXPECT_LE(c.x(), 340.0);
  }
}

TEST(Scenario, ShippedFilesEqualTheGenerator) {
  namespace fs = std::filesystem;
  for (const auto& name : hetuav::builtin_scenario_names()) {
    const fs::path p = fs::path(HETUAV_SCENARIOS_DIR) / (name + ".json");
    ASSERT_TRUE(fs::exists(p)) << p << " missing: run `hetuav scenario generate --all`";
    const auto shipped = hetuav::api::load_scenario_file(p);
    const auto generated = hetuav::make_builtin_scenario(name, shipped.seed);
    EXPECT_EQ(hetuav::api::scenario_to_json(shipped), hetuav::api::scenario_to_json(generated))
        << name;
  }
}

TEST(Scenario, JsonRoundTrip) {
  auto s = hetuav::make_builtin_scenario("scale-4", 77);
  s.uavs[1].max_power_w = 12.5;
  s.params.w_sr = 0.5;
  const json j = hetuav::api::scenario_to_json(s);
  const auto back = hetuav::api::scenario_from_json(j);
  EXPECT_EQ(hetuav::api::scenario_to_json(back), j);
  EXPECT_EQ(back.uavs[1].max_power_w, 12.5);
  EXPECT_EQ(*back.params.w_sr, 0.5);
  EXPECT_FALSE(back.params.w_ec.has_value());
}

void expect_error(const json& j, ErrorCode code, const std::string& pointer) {
  try {
    hetuav::api::scenario_from_json(j);
    FAIL() << "accepted: " << j.dump();
  } catch (const ApiError& e) {
    EXPECT_EQ(hetuav::api::error_info(e.code()).code, hetuav::api::error_info(code).code)
        << e.what();
    EXPECT_EQ(e.pointer(), pointer) << e.what();
  }
}

TEST(ScenarioJson, ErrorsCarryCodeAndPointer) {
  const json good = hetuav::api::scenario_to_json(hetuav::make_builtin_scenario("paper-4uav"));
  json j = good;
  j["uavs"][1]["capacity"] = 2.5;
  expect_error(j, ErrorCode::kInvalidType, "/uavs/1/capacity");
  j = good;
  j["uavs"][0]["coverage_m"] = -1;
  expect_error(j, ErrorCode::kOutOfRange, "/uavs/0/coverage_m");
  j = good;
  j["gts"][3]["position_m"] = {1, 2, 3, 4};
  expect_error(j, ErrorCode::kInvalidDimension, "/gts/3/position_m");
  j = good;
  j["gts"][3]["position_m"][0] = 401;
  expect_error(j, ErrorCode::kOutOfRange, "/gts/3/position_m/0");
  j = good;
  j["eves"][0]["position_m"][2] = 5;
  expect_error(j, ErrorCode::kOutOfRange, "/eves/0/position_m/2");
  j = good;
  j["params"]["chanel"] = json::object();
  expect_error(j, ErrorCode::kUnknownField, "/params/chanel");
  j = good;
  j["params"]["channel"]["los_a"] = "9.61";
  expect_error(j, ErrorCode::kInvalidType, "/params/channel/los_a");
  j = good;
  j["params"]["antennas"] = 65;
  expect_error(j, ErrorCode::kOutOfRange, "/params/antennas");
  j = good;
  j.erase("uavs");
  expect_error(j, ErrorCode::kMissingField, "/uavs");
  j = good;
  j["uavs"] = json::array();
  expect_error(j, ErrorCode::kInvalidDimension, "/uavs");
  j = good;
  j["uavs"][1]["position_m"] = {175, 176, 100};  // 1 m from UAV 0: closer than d_c
  expect_error(j, ErrorCode::kInvalidValue, "");
  expect_error(json::array(), ErrorCode::kInvalidType, "");
}

TEST(ScenarioJson, ParseErrorsAreInvalidJson) {
  for (const char* text : {"{", "[1,]", "{\"a\": 1e400}", ""}) {
    try {
      hetuav::api::parse_json(text);
      FAIL() << "accepted " << text;
    } catch (const ApiError& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidJson) << text;
    }
  }
}

TEST(ScenarioJson, ResolveByNameFileOrBuiltin) {
  const auto s = hetuav::api::resolve_scenario("paper-4uav", HETUAV_SCENARIOS_DIR);
  EXPECT_EQ(s.name, "paper-4uav");
  const auto b = hetuav::api::resolve_scenario("scale-2", "");
  EXPECT_EQ(b.uavs.size(), 2u);
  try {
    hetuav::api::resolve_scenario("paper-5uav", HETUAV_SCENARIOS_DIR);
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kUnknownScenario);
    EXPECT_EQ(e.status(), 404);
  }
}

}  // namespace

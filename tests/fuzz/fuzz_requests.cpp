// libFuzzer target for the request parsers of every route that takes a body: the first byte
// picks the route (precode, evaluate, plan), the rest is the body. Every input must end in a
// parsed request or an ApiError; anything else (a crash, a sanitizer report, another
// exception) is a bug. For precode requests that parse, the matched filter is run and the
// response built, so the mapping back to JSON is exercised too.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hetuav/api/errors.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/precode_json.hpp"
#include "hetuav/precoding/precoder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view body(reinterpret_cast<const char*>(data + 1), size - 1);
  // Small bounds keep each input cheap (the service's bounds are larger, the code the same).
  hetuav::api::RequestLimits limits;
  limits.max_uavs = 8;
  limits.max_gts = 64;
  limits.max_eves = 16;
  limits.max_antennas = 8;
  try {
    const auto j = hetuav::api::parse_json(body);
    switch (data[0] % 3) {
      case 0: {
        const auto req = hetuav::api::parse_precode_request(j, limits);
        hetuav::MrtPrecoder mrt;
        const auto rep = mrt.precode(req.problem, nullptr);
        (void)hetuav::api::precode_response(req, rep).dump(
            -1, ' ', false, nlohmann::json::error_handler_t::replace);
        break;
      }
      case 1: {
        const auto req = hetuav::api::parse_evaluate_request(j, limits);
        (void)hetuav::api::evaluate_response(req).dump(-1, ' ', false,
                                                       nlohmann::json::error_handler_t::replace);
        break;
      }
      default:
        (void)hetuav::api::parse_plan_request(j, limits);
        break;
    }
  } catch (const hetuav::api::ApiError& e) {
    (void)hetuav::api::problem_json(e).dump(-1, ' ', false,
                                            nlohmann::json::error_handler_t::replace);
  }
  return 0;
}

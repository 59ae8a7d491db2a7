// JSON mapping of scenarios (the files under scenarios/).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "hetuav/model/scenario.hpp"

namespace hetuav::api {

nlohmann::json scenario_to_json(const Scenario& s);
/// Strict reader: unknown keys, wrong types and out-of-range values throw ApiError with the
/// JSON pointer. Missing parameters take docs/model.md defaults. The result is validated.
Scenario scenario_from_json(const nlohmann::json& j);

/// Reads a scenario file; throws ApiError (bad content) or std::runtime_error (I/O).
Scenario load_scenario_file(const std::filesystem::path& path);
/// Writes a scenario as pretty JSON with a trailing newline.
void save_scenario_file(const Scenario& s, const std::filesystem::path& path);

/// Resolves a scenario by name or path: an existing file path is loaded; otherwise
/// `<dir>/<name>.json`; otherwise a built-in recipe of that name at its default seed.
/// Throws ApiError(kUnknownScenario) when none matches.
Scenario resolve_scenario(const std::string& name_or_path, const std::filesystem::path& dir);

}  // namespace hetuav::api

// Subcommands of the offline `hetuav` tool, as a library the tests can call.
#pragma once

#include <CLI/CLI.hpp>
#include <iosfwd>
#include <string>

#include "hetuav/planning/environment.hpp"

namespace hetuav::cli {

/// Adds every subcommand to `app`.
void register_commands(CLI::App& app);
/// Runs the selected subcommand; returns the process exit code (errors printed to stderr).
int run_selected(const CLI::App& app);

struct EpisodeOptions {
  std::string scenario = "paper-4uav";  ///< name or path
  std::string scenarios_dir;            ///< where named scenario files live
  std::uint64_t seed = 30;              ///< channel (and random-policy) seed
  int slots = 0;                        ///< 0: the scenario's N_T
  std::string motion = "random";        ///< hover | random
  std::string precoder = "mrt";         ///< mrt
  double mrt_common_fraction = 0.0;
  bool table = true;  ///< print the per-slot table
};

/// Answers one /v1/precode request body: writes the response (exit 0) or a problem+json body
/// (exit 2 for a bad request) to `out`.
int run_precode(const std::string& body, std::ostream& out);

/// Answers one /v1/plan request body with the policies of a directory.
int run_plan(const std::string& body, const std::string& policies_dir, std::ostream& out);

/// Plays one offline episode and prints a per-slot table and a summary to `out`.
EpisodeTotals run_episode(const EpisodeOptions& options, std::ostream& out);

}  // namespace hetuav::cli

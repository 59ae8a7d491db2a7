// hetuav-sim: whole episodes of a named scenario for given seeds and methods, either against
// the service (--server URL: /v1/plan for the policy, /v1/precode warm-started from the
// previous slot) or in-process (--local: the same loop with the core precoder and the local
// policy registry). Writes per-slot JSONL, summary.json and summary.md.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "hetuav/planning/environment.hpp"

namespace hetuav::client {

struct SimOptions {
  std::string scenario = "paper-4uav";  ///< name (scenarios_dir) or JSON file
  std::string scenarios_dir;            ///< default: the source tree's scenarios/
  std::vector<std::uint64_t> seeds = {30};
  /// policy (the --policy one), policy:NAME, expert, sca, hover, random
  std::vector<std::string> methods = {"hover"};
  std::string policy;        ///< for the policy method
  std::string policies_dir;  ///< --local policy method: where it lives
  int slots = 0;             ///< 0: the scenario's N_T
  std::string out_dir = "sim-out";
  std::string server;        ///< base URL; empty = local
  std::string api_key;       ///< the service's API key (ClientOptions::api_key)
  std::string ca_cert_file;  ///< https: the CA to verify the service with
  std::string precoder = "s2dc";
  std::optional<double> deadline_ms;  ///< per precode
  int max_iterations = 30;            ///< precoder iteration budget (MethodOptions)
  bool progress = true;               ///< a progress line on a terminal (never when not a TTY)
  /// Policies choose among safe actions (/v1/plan's mask). Then any out-of-area or collision
  /// event of a policy run is a safety failure.
  bool mask = true;
  void validate() const;  ///< throws std::invalid_argument naming the field
};

struct RunSummary {
  std::string method;
  std::uint64_t seed = 0;
  int slots = 0;
  double cumulative_secrecy_bps_hz = 0.0, cumulative_objective_bps_hz = 0.0;
  double energy_j = 0.0, reward = 0.0;
  int collisions = 0, out_of_area = 0;
  double wall_s = 0.0, mean_precode_ms = 0.0, mean_plan_ms = 0.0;
  int retries = 0;
  /// Out-of-area and collision events of a masked policy (the safe-action rule excludes them).
  int safety_failures = 0;
};

/// Copies an episode's totals (and N_T) into a summary.
void set_totals(RunSummary& s, const EpisodeTotals& totals, int slots);

/// One run as in summary.json's "runs" array, and back (the trainer merges summaries).
nlohmann::json run_summary_json(const RunSummary& s);
RunSummary run_summary_from_json(const nlohmann::json& j);

/// Runs every (method, seed) episode; writes the outputs; returns the summaries. Throws
/// std::runtime_error with a clear message when the service fails (after the client's
/// retries) or an input is wrong.
std::vector<RunSummary> run_sim(const SimOptions& options, std::ostream& log);

/// The across-seeds table (mean and standard deviation per method), markdown.
std::string summary_table(const std::vector<RunSummary>& runs);

}  // namespace hetuav::client

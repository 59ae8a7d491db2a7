// hetuav-sim: flags -> SimOptions -> run_sim (a thin main over the library the tests link).
#include <CLI/CLI.hpp>
#include <iostream>

#include "hetuav/client/sim.hpp"

int main(int argc, char** argv) {
  hetuav::client::SimOptions o;
  CLI::App app{"hetuav-sim: whole episodes against hetuav-server (or in-process with --local)"};
  app.add_option("--scenario", o.scenario, "Scenario name or JSON file")->capture_default_str();
  app.add_option("--scenarios-dir", o.scenarios_dir, "Directory of named scenarios");
  app.add_option("--seeds", o.seeds, "Channel/motion seeds, e.g. 30,40,50,60")->delimiter(',');
  app.add_option("--methods", o.methods,
                 "policy (--policy), policy:NAME, expert, sca (SCA trajectory; with the s2dc "
                 "precoder: SCA-S2DC), hover, random (comma separated). A coupled policy (ISAC / "
                 "MASAC: movement x precoding codebook) precodes with its own choices")
      ->delimiter(',');
  app.add_option("--policy", o.policy, "Policy name for the policy method");
  app.add_option("--policies", o.policies_dir, "Policy directory (--local policy method)");
  app.add_option("--slots", o.slots, "Slots per episode (default: the scenario's)");
  app.add_option("--out", o.out_dir, "Output directory")->capture_default_str();
  app.add_option("--precoder", o.precoder, "s2dc | mrt | zf | direct")->capture_default_str();
  app.add_option("--deadline-ms", o.deadline_ms, "Per-slot precoding deadline");
  app.add_option("--max-iterations", o.max_iterations,
                 "Precoder iteration budget (S2DC: DC iterations)")
      ->capture_default_str();
  auto* server =
      app.add_option("--server", o.server, "Service base URL, e.g. http://127.0.0.1:8080");
  app.add_option("--api-key", o.api_key, "The service's API key (sent as a bearer token)")
      ->envname("HETUAV_API_KEY");
  app.add_option("--ca-cert", o.ca_cert_file, "https: CA certificates (PEM) to verify the service")
      ->envname("HETUAV_CA_CERT");
  bool local = false;
  auto* loc = app.add_flag("--local", local, "Run the same loop in-process");
  server->excludes(loc);
  app.add_flag("!--no-progress", o.progress, "No progress line");
  app.add_flag("!--no-mask", o.mask,
               "Policies choose among all actions, not only the safe ones (see /v1/plan mask)");
  CLI11_PARSE(app, argc, argv);
  if (!local && o.server.empty()) {
    std::cerr << "hetuav-sim: give --server URL or --local\n";
    return 2;
  }
  try {
    const auto runs = hetuav::client::run_sim(o, std::cout);
    for (const auto& r : runs)
      if (r.safety_failures > 0) {
        std::cerr << "hetuav-sim: a masked policy left the area or collided (SAFETY FAILURE "
                     "above)\n";
        return 3;
      }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "hetuav-sim: " << e.what() << "\n";
    return 1;
  }
}

#include "hetuav/cli/commands.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "hetuav/api/errors.hpp"
#include "hetuav/api/json_reader.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/precode_json.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/planning/simple_policies.hpp"
#include "hetuav/precoding/s2dc.hpp"

#ifndef HETUAV_SCENARIOS_DIR
#define HETUAV_SCENARIOS_DIR ""
#endif

namespace hetuav::cli {
namespace {

struct State {
  EpisodeOptions episode;
  std::string gen_name = "paper-4uav";
  std::uint64_t gen_seed = kDefaultScenarioSeed;
  std::string gen_out;
  bool gen_all = false;
  std::string precode_input;  // empty or "-": stdin
  std::string plan_input;
  std::string policies_dir;
};
State& state() {
  static State s;
  return s;
}

std::string default_scenarios_dir() {
  if (const char* env = std::getenv("HETUAV_SCENARIOS_DIR")) return env;
  return HETUAV_SCENARIOS_DIR;
}

std::shared_ptr<Precoder> make_precoder(const EpisodeOptions& o) {
  if (o.precoder == "mrt") return std::make_shared<MrtPrecoder>(MrtOptions{o.mrt_common_fraction});
  if (o.precoder == "s2dc") return std::make_shared<S2dcPrecoder>();
  throw std::invalid_argument("unknown precoder '" + o.precoder + "' (available: mrt, s2dc)");
}

int scenario_generate() {
  namespace fs = std::filesystem;
  const State& s = state();
  if (s.gen_all) {
    const fs::path dir =
        s.gen_out.empty() ? fs::path(default_scenarios_dir()) : fs::path(s.gen_out);
    fs::create_directories(dir);
    for (const auto& name : builtin_scenario_names()) {
      const fs::path p = dir / (name + ".json");
      api::save_scenario_file(make_builtin_scenario(name, s.gen_seed), p);
      std::cerr << "wrote " << p.string() << "\n";
    }
    return 0;
  }
  const Scenario sc = make_builtin_scenario(s.gen_name, s.gen_seed);
  if (s.gen_out.empty()) {
    std::cout << api::scenario_to_json(sc).dump(2) << "\n";
  } else {
    api::save_scenario_file(sc, s.gen_out);
  }
  return 0;
}

std::string read_input(const std::string& path) {
  std::stringstream ss;
  if (path.empty() || path == "-") {
    ss << std::cin.rdbuf();
  } else {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open " + path);
    ss << in.rdbuf();
  }
  return ss.str();
}

}  // namespace

int run_precode(const std::string& body, std::ostream& out) {
  try {
    const api::PrecodeRequest req = api::parse_precode_request(api::parse_json(body));
    const auto precoder = make_precoder(req.method, req.options);
    const PrecodeReport rep =
        precoder->precode(req.problem, req.warm_start ? &*req.warm_start : nullptr);
    out << api::json_text(api::precode_response(req, rep)) << "\n";
    return 0;
  } catch (const api::ApiError& e) {
    out << api::json_text(api::problem_json(e)) << "\n";
    return 2;
  }
}

int run_plan(const std::string& body, const std::string& policies_dir, std::ostream& out) {
  try {
    const api::PlanRequest req = api::parse_plan_request(api::parse_json(body));
    const api::PolicyRegistry reg = api::PolicyRegistry::load_dir(policies_dir);
    for (const auto& [file, err] : reg.errors())
      std::cerr << "policy " << file << " refused: " << err << "\n";
    out << api::json_text(api::plan(reg, req)) << "\n";
    return 0;
  } catch (const api::ApiError& e) {
    out << api::json_text(api::problem_json(e)) << "\n";
    return 2;
  }
}

EpisodeTotals run_episode(const EpisodeOptions& o, std::ostream& out) {
  Scenario sc = api::resolve_scenario(
      o.scenario, o.scenarios_dir.empty() ? default_scenarios_dir() : o.scenarios_dir);
  if (o.slots > 0) sc.params.slots = o.slots;
  if (o.motion != "hover" && o.motion != "random")
    throw std::invalid_argument("unknown motion '" + o.motion + "' (available: hover, random)");
  Environment env(sc, make_precoder(o));
  env.reset(o.seed);
  const int K = static_cast<int>(sc.uavs.size());
  char line[256];
  std::snprintf(line, sizeof line,
                "scenario %s (layout seed %llu), %d UAVs, %zu GTs, %zu Eves, "
                "%d slots, channel seed %llu, motion %s, precoder %s\n",
                sc.name.c_str(), static_cast<unsigned long long>(sc.seed), K, sc.gts.size(),
                sc.eves.size(), sc.params.slots, static_cast<unsigned long long>(o.seed),
                o.motion.c_str(), o.precoder.c_str());
  out << line;
  if (o.table) out << " slot  served   F[b/s/Hz]  sum S[b/s/Hz]   energy[J]   reward  col  oob\n";
  while (!env.done()) {
    const int slot = env.state().slot;
    const auto actions = o.motion == "hover" ? hover_actions(env.action_space(), K)
                                             : random_actions(env.action_space(), K, o.seed, slot);
    const StepResult r = env.step(actions);
    if (!o.table) continue;
    int col = 0, oob = 0;
    double energy = 0.0, reward = 0.0;
    for (int k = 0; k < K; ++k) {
      col += r.collision[static_cast<std::size_t>(k)];
      oob += r.out_of_area[static_cast<std::size_t>(k)];
      energy += r.energy_j[static_cast<std::size_t>(k)];
      reward += r.rewards[static_cast<std::size_t>(k)] / K;
    }
    std::snprintf(line, sizeof line, "%5d  %6d  %10.4f  %13.4f  %10.2f  %7.4f  %3d  %3d\n", r.slot,
                  r.served, r.objective, r.r_sr, energy, reward, col, oob);
    out << line;
  }
  const EpisodeTotals& t = env.totals();
  std::snprintf(line, sizeof line,
                "summary: cumulative secrecy %.4f b/s/Hz, cumulative F %.4f b/s/Hz, energy %.1f J, "
                "reward %.4f, collisions %d, out-of-area %d\n",
                t.cumulative_secrecy, t.cumulative_objective, t.energy_j, t.reward, t.collisions,
                t.out_of_area);
  out << line;
  return t;
}

void register_commands(CLI::App& app) {
  State& s = state();
  auto* ep = app.add_subcommand("episode", "Play one offline episode and print a per-slot table");
  ep->add_option("--scenario", s.episode.scenario, "Scenario name or JSON file")
      ->capture_default_str();
  ep->add_option("--scenarios-dir", s.episode.scenarios_dir,
                 "Directory of named scenario files (default: the source tree's scenarios/)");
  ep->add_option("--seed", s.episode.seed, "Channel and random-motion seed")->capture_default_str();
  ep->add_option("--slots", s.episode.slots, "Slots to play (default: the scenario's N_T)");
  ep->add_option("--motion", s.episode.motion, "hover | random")->capture_default_str();
  ep->add_option("--precoder", s.episode.precoder, "mrt | s2dc")->capture_default_str();
  ep->add_option("--mrt-common-fraction", s.episode.mrt_common_fraction,
                 "Budget share of the MRT common stream")
      ->capture_default_str();
  ep->add_flag("!--no-table", s.episode.table, "Print only the summary");

  auto* pc = app.add_subcommand(
      "precode", "Read a /v1/precode request (JSON) and print its response (see docs/api.md)");
  pc->add_option("--input", s.precode_input, "Request file (default: stdin)");

  auto* pl = app.add_subcommand(
      "plan", "Read a /v1/plan request (JSON) and print each UAV's next action (see docs/api.md)");
  pl->add_option("--input", s.plan_input, "Request file (default: stdin)");
  pl->add_option("--policies", s.policies_dir, "Directory of policy files")->required();

  auto* sc = app.add_subcommand("scenario", "Scenario tools");
  sc->require_subcommand(1);
  sc->add_subcommand("list", "List the built-in scenario recipes");
  auto* gen = sc->add_subcommand("generate", "Generate a built-in scenario from a layout seed");
  gen->add_option("--name", s.gen_name, "Built-in scenario name")->capture_default_str();
  gen->add_option("--seed", s.gen_seed, "Layout seed")->capture_default_str();
  gen->add_option("--out", s.gen_out, "Output file (or directory with --all); default stdout");
  gen->add_flag("--all", s.gen_all, "Write every built-in scenario into --out (a directory)");
}

int run_selected(const CLI::App& app) {
  try {
    if (app.got_subcommand("precode"))
      return run_precode(read_input(state().precode_input), std::cout);
    if (app.got_subcommand("plan"))
      return run_plan(read_input(state().plan_input), state().policies_dir, std::cout);
    if (app.got_subcommand("episode")) {
      run_episode(state().episode, std::cout);
      return 0;
    }
    if (app.got_subcommand("scenario")) {
      const CLI::App* sc = app.get_subcommand("scenario");
      if (sc->got_subcommand("list")) {
        for (const auto& n : builtin_scenario_names()) std::cout << n << "\n";
        return 0;
      }
      if (sc->got_subcommand("generate")) return scenario_generate();
    }
  } catch (const api::ApiError& e) {
    std::cerr << "error [" << api::error_info(e.code()).code << "]"
              << (e.pointer().empty() ? "" : " at " + e.pointer()) << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 1;
}

}  // namespace hetuav::cli

#include "hetuav/client/sim.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <ostream>
#include <stdexcept>

#include "hetuav/api/client_json.hpp"
#include "hetuav/api/plan_json.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/client/client.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/planning/sca_planner.hpp"
#include "hetuav/planning/simple_policies.hpp"
#include "hetuav/policy/observation.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/precoding/codebook.hpp"
#include "hetuav/runtime/worker_pool.hpp"

#ifndef HETUAV_SCENARIOS_DIR
#define HETUAV_SCENARIOS_DIR ""
#endif

namespace hetuav::client {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

json xy(const Vec2& p) { return json::array({p.x(), p.y()}); }

// A precoder that times the calls it forwards.
class TimedPrecoder final : public Precoder {
 public:
  explicit TimedPrecoder(std::shared_ptr<Precoder> inner) : inner_(std::move(inner)) {}
  std::string_view name() const override { return inner_->name(); }
  PrecodeReport precode(const PrecodingProblem& p, const Precoders* warm) override {
    const auto t0 = Clock::now();
    PrecodeReport r = inner_->precode(p, warm);
    last_ms = ms_since(t0);
    return r;
  }
  double last_ms = 0.0;

 private:
  std::shared_ptr<Precoder> inner_;
};

// Coupled policies (the ISAC/MASAC baselines) choose each UAV's precoding with its movement:
// while choices are set the environment precodes with the codebook (closed form, in-process)
// instead of the configured precoder.
class ChoicePrecoder final : public Precoder {
 public:
  explicit ChoicePrecoder(std::shared_ptr<Precoder> inner) : inner_(std::move(inner)) {}
  std::string_view name() const override { return coupled_ ? codebook_.name() : inner_->name(); }
  void set_choices(std::vector<int> entries) {
    coupled_ = !entries.empty();
    if (coupled_) codebook_.set_choices(std::move(entries));
  }
  PrecodeReport precode(const PrecodingProblem& p, const Precoders* warm) override {
    return coupled_ ? codebook_.precode(p, warm) : inner_->precode(p, warm);
  }

 private:
  std::shared_ptr<Precoder> inner_;
  CodebookPrecoder codebook_;
  bool coupled_ = false;
};

// "policy" -> --policy; "policy:NAME" -> NAME; otherwise empty.
std::string policy_of(const std::string& method, const std::string& default_policy) {
  if (method == "policy") return default_policy;
  if (method.rfind("policy:", 0) == 0) return method.substr(7);
  return "";
}

}  // namespace

void SimOptions::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("hetuav-sim: " + what);
  };
  require(!scenario.empty(), "--scenario is empty");
  require(!seeds.empty(), "--seeds is empty");
  require(!methods.empty(), "--methods is empty");
  for (const auto& m : methods) {
    const bool is_policy = m == "policy" || m.rfind("policy:", 0) == 0;
    require(
        is_policy || m == "expert" || m == "sca" || m == "hover" || m == "random",
        "unknown method '" + m + "' (available: policy, policy:NAME, expert, sca, hover, random)");
    if (is_policy) {
      require(!policy_of(m, policy).empty(),
              "the policy method needs --policy NAME (or use policy:NAME)");
      require(!server.empty() || !policies_dir.empty(),
              "the policy method with --local needs --policies DIR");
    }
  }
  require(slots >= 0, "--slots must be >= 0");
  require(is_precoder_method(precoder),
          "unknown precoder '" + precoder + "' (available: s2dc, mrt, zf, direct)");
  require(!out_dir.empty(), "--out is empty");
  if (deadline_ms) require(*deadline_ms > 0, "--deadline-ms must be positive");
  require(max_iterations >= 1, "--max-iterations must be >= 1");
}

void set_totals(RunSummary& s, const EpisodeTotals& t, int slots) {
  s.slots = slots;
  s.cumulative_secrecy_bps_hz = t.cumulative_secrecy;
  s.cumulative_objective_bps_hz = t.cumulative_objective;
  s.energy_j = t.energy_j;
  s.reward = t.reward;
  s.collisions = t.collisions;
  s.out_of_area = t.out_of_area;
}

json run_summary_json(const RunSummary& s) {
  return {{"method", s.method},
          {"seed", s.seed},
          {"slots", s.slots},
          {"cumulative_secrecy_bps_hz", s.cumulative_secrecy_bps_hz},
          {"cumulative_objective_bps_hz", s.cumulative_objective_bps_hz},
          {"energy_j", s.energy_j},
          {"reward", s.reward},
          {"collisions", s.collisions},
          {"out_of_area", s.out_of_area},
          {"wall_s", s.wall_s},
          {"mean_precode_ms", s.mean_precode_ms},
          {"mean_plan_ms", s.mean_plan_ms},
          {"retries", s.retries},
          {"safety_failures", s.safety_failures}};
}

RunSummary run_summary_from_json(const json& j) {
  RunSummary s;
  s.method = j.at("method").get<std::string>();
  s.seed = j.at("seed").get<std::uint64_t>();
  s.slots = j.at("slots").get<int>();
  s.cumulative_secrecy_bps_hz = j.at("cumulative_secrecy_bps_hz").get<double>();
  s.cumulative_objective_bps_hz = j.at("cumulative_objective_bps_hz").get<double>();
  s.energy_j = j.at("energy_j").get<double>();
  s.reward = j.at("reward").get<double>();
  s.collisions = j.at("collisions").get<int>();
  s.out_of_area = j.at("out_of_area").get<int>();
  s.wall_s = j.at("wall_s").get<double>();
  s.mean_precode_ms = j.at("mean_precode_ms").get<double>();
  s.mean_plan_ms = j.at("mean_plan_ms").get<double>();
  s.retries = j.at("retries").get<int>();
  s.safety_failures = j.value("safety_failures", 0);
  return s;
}

namespace {

namespace fs = std::filesystem;

// What every episode of a run_sim call shares: the scenario, the service (remote) or the
// policies (local), the planners.
struct SimContext {
  explicit SimContext(const SimOptions& options) : o(options) {}
  const SimOptions& o;
  Scenario sc;
  bool remote = false;
  bool tty = false;
  int K = 0;
  std::shared_ptr<Client> client;
  std::optional<api::PolicyRegistry> registry;
  std::optional<WorkerPool> inference_pool;
  MethodOptions mo;
  std::optional<HeuristicExpert> expert;
  std::optional<ScaPlanner> sca;
};

void prepare(SimContext& c) {
  const SimOptions& o = c.o;
  c.sc = api::resolve_scenario(o.scenario, o.scenarios_dir.empty() ? fs::path(HETUAV_SCENARIOS_DIR)
                                                                   : fs::path(o.scenarios_dir));
  if (o.slots > 0) c.sc.params.slots = o.slots;
  fs::create_directories(o.out_dir);
  api::save_scenario_file(c.sc, fs::path(o.out_dir) / "scenario.json");
  c.remote = !o.server.empty();
  c.tty = o.progress && ::isatty(STDERR_FILENO);
  if (c.remote) {
    ClientOptions co;
    co.base_url = o.server;
    co.api_key = o.api_key;
    co.ca_cert_file = o.ca_cert_file;
    c.client = std::make_shared<Client>(co);
    auto live = c.client->live();
    if (!live.ok()) throw std::runtime_error("cannot reach the service: " + live.error().message());
  }
  if (!c.remote && !o.policies_dir.empty())
    c.registry = api::PolicyRegistry::load_dir(o.policies_dir);
  // --local spreads a plan's UAVs over two threads, as the service does by default.
  if (c.registry) c.inference_pool.emplace(2);
  c.mo.deadline_ms = o.deadline_ms;
  c.mo.max_iterations = o.max_iterations;
  c.K = static_cast<int>(c.sc.uavs.size());
  c.expert.emplace(c.sc);
  c.sca.emplace(c.sc);
}

// One slot's actions of `method`; a policy's codebook entries go to `choice`. plan_ms: the time
// the planner or the policy took.
std::vector<int> choose_actions(SimContext& c, const std::string& method, std::uint64_t seed,
                                const Environment& env, api::PlanRequest& pr,
                                ChoicePrecoder& choice, double& plan_ms) {
  const int slot = env.state().slot;
  plan_ms = 0.0;
  if (method == "hover") return hover_actions(env.action_space(), c.K);
  if (method == "random") return random_actions(env.action_space(), c.K, seed, slot);
  const auto t0 = Clock::now();
  if (method == "expert" || method == "sca") {
    std::vector<int> actions = method == "expert" ? c.expert->act(env.state().uav_positions)
                                                  : c.sca->act(env.state().uav_positions);
    plan_ms = ms_since(t0);
    return actions;
  }
  pr.state.uav_positions = env.state().uav_positions;
  // The moves of the last slot (the replies' actions): v2 policies read them as velocities.
  pr.previous_actions = env.state().previous_moves;
  api::PlanReply reply;
  if (c.remote) {
    auto r = c.client->plan(pr);
    if (!r.ok()) throw std::runtime_error("/v1/plan failed: " + r.error().message());
    reply = std::move(r).value();
  } else {
    reply = api::parse_plan_response(api::plan(*c.registry, pr, &*c.inference_pool));
  }
  plan_ms = ms_since(t0);
  std::vector<int> actions, entries;
  for (const auto& a : reply.actions) {
    actions.push_back(a.action);
    if (a.codebook_entry >= 0) entries.push_back(a.codebook_entry);
  }
  if (!entries.empty() && entries.size() != reply.actions.size())
    throw std::runtime_error("/v1/plan: precoding given for some UAVs only");
  choice.set_choices(std::move(entries));
  return actions;
}

// One slot's row of the episode's .jsonl file.
json slot_row(const StepResult& r, const std::vector<int>& actions, const ChoicePrecoder& choice,
              double precode_ms, double plan_ms, int K) {
  double energy = 0.0, reward = 0.0;
  for (int k = 0; k < K; ++k) {
    energy += r.energy_j[static_cast<std::size_t>(k)];
    reward += r.rewards[static_cast<std::size_t>(k)] / K;
  }
  json row = {{"slot", r.slot},
              {"actions", actions},
              {"positions_m", json::array()},
              {"served", r.served},
              {"objective_bps_hz", r.objective},
              {"sum_secrecy_bps_hz", r.r_sr},
              {"energy_j", energy},
              {"reward", reward},
              {"collisions", json::array()},
              {"out_of_area", json::array()},
              {"precoder", std::string(choice.name())},
              {"precode_status", std::string(to_string(r.precode.status))},
              {"precode_ms", precode_ms},
              {"solver_ms", r.precode.solve_ms},
              {"plan_ms", plan_ms}};
  for (const auto& p : r.positions) row["positions_m"].push_back(xy(p));
  for (int k = 0; k < K; ++k) {
    row["collisions"].push_back(static_cast<bool>(r.collision[static_cast<std::size_t>(k)]));
    row["out_of_area"].push_back(static_cast<bool>(r.out_of_area[static_cast<std::size_t>(k)]));
  }
  return row;
}

// One episode of `method` on channel seed `seed`: its rows in <out>/<method>-seed<seed>.jsonl.
RunSummary run_episode(SimContext& c, const std::string& method, std::uint64_t seed) {
  const SimOptions& o = c.o;
  std::shared_ptr<Precoder> inner =
      c.remote
          ? std::shared_ptr<Precoder>(std::make_shared<RemotePrecoder>(c.client, o.precoder, c.mo))
          : std::shared_ptr<Precoder>(make_precoder(o.precoder, c.mo));
  auto choice = std::make_shared<ChoicePrecoder>(inner);
  auto timed = std::make_shared<TimedPrecoder>(choice);
  Environment env(c.sc, timed);
  env.reset(seed);
  const std::uint64_t retries0 = c.client ? c.client->stats().retries : 0;
  std::string file_stem = method;
  std::replace(file_stem.begin(), file_stem.end(), ':', '-');
  const fs::path rows_path =
      fs::path(o.out_dir) / (file_stem + "-seed" + std::to_string(seed) + ".jsonl");
  std::ofstream rows(rows_path);
  if (!rows) throw std::runtime_error("cannot write " + rows_path.string());
  RunSummary s;
  s.method = method;
  s.seed = seed;
  const auto t_run = Clock::now();
  double plan_ms_total = 0.0, precode_ms_total = 0.0;
  // The policy's view of the swarm: only the UAV positions change from slot to slot.
  api::PlanRequest pr;
  pr.policy = policy_of(method, o.policy);
  pr.state = swarm_state(c.sc, env.state().uav_positions);
  pr.altitude_m = c.sc.params.altitude_m;
  pr.mask = o.mask;
  pr.collision_m = c.sc.params.collision_m;
  while (!env.done()) {
    const int slot = env.state().slot;
    double plan_ms = 0.0;
    const std::vector<int> actions = choose_actions(c, method, seed, env, pr, *choice, plan_ms);
    StepResult r;
    try {
      r = env.step(actions);
    } catch (const RemoteError& e) {
      throw std::runtime_error("/v1/precode failed at slot " + std::to_string(slot) + ": " +
                               e.what());
    }
    plan_ms_total += plan_ms;
    precode_ms_total += timed->last_ms;
    rows << slot_row(r, actions, *choice, timed->last_ms, plan_ms, c.K).dump() << "\n";
    if (c.tty) {
      char line[160];
      std::snprintf(line, sizeof line, "\r%-7s seed %-4llu slot %3d/%-3d F %7.3f  %6.0f ms/slot",
                    method.c_str(), static_cast<unsigned long long>(seed), r.slot + 1,
                    c.sc.params.slots, r.objective, ms_since(t_run) / (r.slot + 1));
      std::fputs(line, stderr);
    }
  }
  if (c.tty) std::fputs("\n", stderr);
  set_totals(s, env.totals(), c.sc.params.slots);
  s.wall_s = ms_since(t_run) / 1e3;
  s.mean_precode_ms = precode_ms_total / s.slots;
  s.mean_plan_ms = plan_ms_total / s.slots;
  s.retries = static_cast<int>((c.client ? c.client->stats().retries : 0) - retries0);
  if (o.mask && !policy_of(method, o.policy).empty())
    s.safety_failures = s.collisions + s.out_of_area;
  return s;
}

// summary.json and summary.md in the output directory; the table goes to `log` too.
void write_summary(const SimContext& c, const std::vector<RunSummary>& runs, std::ostream& log) {
  const SimOptions& o = c.o;
  json js = {{"scenario", c.sc.name},
             {"mode", c.remote ? "server" : "local"},
             {"server", o.server},
             {"precoder", o.precoder},
             {"max_iterations", o.max_iterations},
             {"slots", c.sc.params.slots},
             {"runs", json::array()}};
  for (const auto& s : runs) js["runs"].push_back(run_summary_json(s));
  std::ofstream(fs::path(o.out_dir) / "summary.json") << js.dump(2) << "\n";
  const std::string table = summary_table(runs);
  std::ofstream(fs::path(o.out_dir) / "summary.md")
      << "# " << c.sc.name << " (" << (c.remote ? "server " + o.server : std::string("local"))
      << ", precoder " << o.precoder << ", " << c.sc.params.slots << " slots)\n\n"
      << table;
  log << table;
}

}  // namespace

std::vector<RunSummary> run_sim(const SimOptions& o, std::ostream& log) {
  o.validate();
  SimContext c(o);
  prepare(c);
  std::vector<RunSummary> runs;
  for (const auto& method : o.methods) {
    for (const auto seed : o.seeds) {
      const RunSummary s = run_episode(c, method, seed);
      runs.push_back(s);
      char line[256];
      std::snprintf(line, sizeof line,
                    "%s seed %llu: secrecy %.4f b/s/Hz, energy %.1f J, reward %.4f, collisions %d, "
                    "out-of-area %d, %.2f s\n",
                    method.c_str(), static_cast<unsigned long long>(seed),
                    s.cumulative_secrecy_bps_hz, s.energy_j, s.reward, s.collisions, s.out_of_area,
                    s.wall_s);
      log << line;
      if (s.safety_failures > 0)
        log << "SAFETY FAILURE: " << method << " seed " << seed << ": " << s.safety_failures
            << " out-of-area or collision events of a masked policy\n";
    }
  }
  write_summary(c, runs, log);
  return runs;
}

std::string summary_table(const std::vector<RunSummary>& runs) {
  std::map<std::string, std::vector<const RunSummary*>> by;
  std::vector<std::string> order;
  for (const auto& r : runs) {
    if (!by.count(r.method)) order.push_back(r.method);
    by[r.method].push_back(&r);
  }
  auto stat = [](const std::vector<const RunSummary*>& v, auto get) {
    double m = 0.0, q = 0.0;
    for (auto* r : v) m += get(*r);
    m /= static_cast<double>(v.size());
    for (auto* r : v) q += (get(*r) - m) * (get(*r) - m);
    const double sd = v.size() > 1 ? std::sqrt(q / static_cast<double>(v.size() - 1)) : 0.0;
    char b[64];
    std::snprintf(b, sizeof b, "%.3f ± %.3f", m, sd);
    return std::string(b);
  };
  std::string out =
      "| method | seeds | cumulative secrecy (b/s/Hz) | energy (J) | reward | collisions | "
      "out of area | wall (s) |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : order) {
    const auto& v = by[m];
    out += "| " + m + " | " + std::to_string(v.size()) + " | " +
           stat(v, [](const RunSummary& r) { return r.cumulative_secrecy_bps_hz; }) + " | " +
           stat(v, [](const RunSummary& r) { return r.energy_j; }) + " | " +
           stat(v, [](const RunSummary& r) { return r.reward; }) + " | " +
           stat(v, [](const RunSummary& r) { return static_cast<double>(r.collisions); }) + " | " +
           stat(v, [](const RunSummary& r) { return static_cast<double>(r.out_of_area); }) + " | " +
           stat(v, [](const RunSummary& r) { return r.wall_s; }) + " |\n";
  }
  return out;
}

}  // namespace hetuav::client

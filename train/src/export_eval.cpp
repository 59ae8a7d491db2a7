// Stages 4 and 5: export to the policy format the service loads, and the merged evaluation.
#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

namespace {

bool same_actors(Team& team) {
  const auto first = team.agents[0]->actor()->parameters();
  for (std::size_t k = 1; k < team.agents.size(); ++k) {
    const auto other = team.agents[k]->actor()->parameters();
    for (std::size_t i = 0; i < first.size(); ++i)
      if (!torch::equal(first[i], other[i])) return false;
  }
  return true;
}

}  // namespace

fs::path export_policy(const TrainConfig& c, const fs::path& checkpoint, const std::string& name,
                       std::ostream& log) {
  set_threads(c);
  const Scenario sc = load_scenario(c);
  const int K = static_cast<int>(sc.uavs.size());
  // A coupled checkpoint (isac-coupled, masac-coupled) exports as a coupled policy: its head
  // covers movement x codebook, and /v1/plan answers each UAV's precoding choice too.
  torch::serialize::InputArchive ar;  // read once: a checkpoint with buffers is ~240 MB
  ar.load_from(checkpoint.string());
  const int codebook = checkpoint_codebook(ar);
  const TokenVersion observation = checkpoint_observation(ar);
  Team team(codebook ? coupled_sac(c, sc) : c.sac, K, codebook, observation);
  team.load(ar, checkpoint, nullptr);
  const TokenLayout layout = TokenLayout::of(observation, sc.params);
  api::PolicyExport p;
  p.codebook = codebook;
  p.observation = observation;
  p.name = name;
  p.version = c.policy_version;
  p.scenario = sc.name;
  p.speed_levels_mps = ActionSpace(sc.params).speed_levels();
  // Actors that are all the same network (a shared actor's copies) export as one agent.
  const bool shared = same_actors(team);
  for (int k = 0; k < K; ++k) {
    p.uav_agent.push_back(shared ? 0 : k);
    if (!shared || k == 0)
      p.agents.push_back(to_actor_weights(team.agents[static_cast<std::size_t>(k)]->actor()));
  }
  p.recipe = to_json(c);
  p.recipe["checkpoint"] = checkpoint.filename().string();
  // A DAgger checkpoint names the teacher it learned from (dagger.teacher may say "best").
  if (std::ifstream t(checkpoint.parent_path() / "teacher.json"); t)
    p.recipe["dagger"]["learned_from"] = nlohmann::json::parse(t).at("teacher");
  // Test vectors: each agent's observation at the start and after a few random moves, plus a
  // smaller swarm view (fewer GTs and Eves): the engine must agree on any entity count.
  std::mt19937_64 rng(c.seed);
  std::uniform_real_distribution<double> U(0.0, sc.params.area_m);
  std::uniform_int_distribution<int> move(0, ActionSpace(sc.params).size() - 1);
  torch::NoGradGuard ng;
  for (int k = 0; k < K; ++k) {
    for (int v = 0; v < 3; ++v) {
      std::vector<Vec2> pos;
      for (const auto& u : sc.uavs) pos.push_back(v == 0 ? u.position : Vec2(U(rng), U(rng)));
      std::vector<int> previous;  // the start has none; the random views random previous moves
      for (std::size_t j = 0; v > 0 && j < sc.uavs.size(); ++j) previous.push_back(move(rng));
      SwarmState s = swarm_state(sc, pos, previous);
      if (v == 2) {
        s.gts.resize(std::min<std::size_t>(s.gts.size(), 5));
        s.eves.resize(std::min<std::size_t>(s.eves.size(), 1));
      }
      api::PolicyExport::TestVector tv;
      tv.agent = shared ? 0 : k;
      encode_observation(s, k, tv.tokens, layout);
      const auto logits = team.agents[static_cast<std::size_t>(k)]
                              ->actor()
                              ->forward(tokens_tensor(tv.tokens))[0]
                              .contiguous();
      tv.logits.assign(logits.data_ptr<float>(), logits.data_ptr<float>() + logits.numel());
      p.test_vectors.push_back(std::move(tv));
    }
  }
  const fs::path dir = fs::path(c.out) / "policies";
  const fs::path manifest = api::write_policy(dir, p);
  (void)api::load_policy(manifest);  // the loader's own checks, test vectors included
  log << "export: " << manifest.string() << " (" << p.agents.size() << " agent(s) for " << K
      << " UAVs, test vectors verified)\n";
  return manifest;
}

void merge_eval(const TrainConfig& c, const std::vector<std::string>& policies, std::ostream& log) {
  const fs::path out = fs::path(c.out) / "eval";
  nlohmann::json merged;
  std::vector<client::RunSummary> all;
  std::vector<std::string> dirs = policies;
  dirs.push_back("baselines");
  for (const auto& d : dirs) {
    const fs::path sub = out / d;
    std::ifstream in(sub / "summary.json");
    if (!in) throw std::runtime_error("eval: " + (sub / "summary.json").string() + " missing");
    const nlohmann::json js = nlohmann::json::parse(in);
    if (merged.is_null()) {
      merged = js;
      merged["runs"] = nlohmann::json::array();
      fs::copy_file(sub / "scenario.json", out / "scenario.json",
                    fs::copy_options::overwrite_existing);
    }
    for (const auto& r : js.at("runs")) {
      client::RunSummary s = client::run_summary_from_json(r);
      const std::string seed = std::to_string(s.seed);
      const fs::path from = sub / (s.method + "-seed" + seed + ".jsonl");
      if (s.method == "policy") s.method = d;
      if (fs::exists(from))
        fs::copy_file(from, out / (s.method + "-seed" + seed + ".jsonl"),
                      fs::copy_options::overwrite_existing);
      merged["runs"].push_back(client::run_summary_json(s));
      all.push_back(s);
    }
  }
  std::ofstream(out / "summary.json") << merged.dump(2) << "\n";
  const std::string table = client::summary_table(all);
  std::ofstream(out / "summary.md") << "# " << c.scenario << ": trained policies vs baselines\n\n"
                                    << table;
  log << table;
}

void eval_coupled(const TrainConfig& c, const std::string& run,
                  const std::vector<std::uint64_t>& seeds, std::ostream& log) {
  if (!is_coupled(run))
    throw std::invalid_argument("eval-coupled: run must be isac-coupled or masac-coupled");
  set_threads(c);
  const Scenario sc = load_scenario(c);
  const int K = static_cast<int>(sc.uavs.size());
  Team team(coupled_sac(c, sc), K, kCodebookSize);
  const fs::path ckpt = fs::path(c.out) / run / "checkpoint.pt";
  if (!fs::exists(ckpt))
    throw std::runtime_error("eval-coupled: " + ckpt.string() + " missing (run adapt --run " + run +
                             ")");
  team.load(ckpt, nullptr);
  const fs::path out = fs::path(c.out) / "eval" / run;
  fs::create_directories(out);
  const auto codebook = std::make_shared<CodebookPrecoder>();
  torch::Generator gen = at::detail::createCPUGenerator(c.seed);
  std::vector<client::RunSummary> runs;
  nlohmann::json js = {
      {"scenario", sc.name}, {"precoder", "codebook"}, {"runs", nlohmann::json::array()}};
  TokenMatrix tok;
  torch::NoGradGuard ng;
  for (const auto seed : seeds) {
    Environment env(sc, codebook);
    env.reset(seed);
    const auto t0 = Clock::now();
    double plan_s = 0.0, precode_ms = 0.0;
    while (!env.done()) {
      const auto tp = Clock::now();
      const auto moves =
          split_coupled(team.act(sc, env.state().uav_positions, true, gen, tok), *codebook);
      plan_s += secs_since(tp);
      precode_ms += env.step(moves).precode.solve_ms;
    }
    const auto& T = env.totals();
    client::RunSummary r;
    r.method = run;
    r.seed = seed;
    client::set_totals(r, T, sc.params.slots);
    r.wall_s = secs_since(t0);
    r.mean_plan_ms = 1000.0 * plan_s / sc.params.slots;
    r.mean_precode_ms = precode_ms / sc.params.slots;
    js["runs"].push_back(client::run_summary_json(r));
    runs.push_back(r);
    log << run << " seed " << seed << ": secrecy " << T.cumulative_secrecy << " energy "
        << T.energy_j << " reward " << T.reward << "\n";
  }
  std::ofstream(out / "summary.json") << js.dump(2) << "\n";
  const std::string table = client::summary_table(runs);
  std::ofstream(out / "summary.md") << "# " << c.scenario << ": " << run << " (greedy)\n\n"
                                    << table;
  log << table;
}

void evaluate(const TrainConfig& c, const std::vector<std::uint64_t>& seeds,
              const std::vector<std::string>& policies, std::ostream& log) {
  const fs::path out = fs::path(c.out) / "eval";
  auto run = [&](const std::vector<std::string>& methods, const std::string& policy) {
    client::SimOptions o;
    o.scenario = c.scenario;
    o.seeds = seeds;
    o.methods = methods;
    o.policy = policy;
    o.policies_dir = (fs::path(c.out) / "policies").string();
    o.out_dir = (out / (policy.empty() ? "baselines" : policy)).string();
    o.precoder = c.precoder;
    o.max_iterations = c.precoder_max_iterations;
    fs::create_directories(o.out_dir);
    client::run_sim(o, log);
  };
  for (const auto& p : policies) run({"policy"}, p);
  run({"expert", "sca", "hover", "random"}, "");
  merge_eval(c, policies, log);
}

}  // namespace hetuav::train

#include "hetuav/train/pipeline.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>

#include "hetuav/api/policy_file.hpp"
#include "hetuav/api/scenario_json.hpp"
#include "hetuav/client/sim.hpp"
#include "hetuav/model/random.hpp"
#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/precoding/codebook.hpp"
#include "hetuav/runtime/blas_threads.hpp"
#include "hetuav/train/llm_expert.hpp"
#include "hetuav/train/replay.hpp"

namespace fs = std::filesystem;

namespace hetuav::train {

namespace {

using Clock = std::chrono::steady_clock;
double secs_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Scenario load_scenario(const TrainConfig& c) {
  return api::resolve_scenario(c.scenario, fs::path(HETUAV_SCENARIOS_DIR));
}

std::shared_ptr<Precoder> reward_precoder(const TrainConfig& c) {
  MethodOptions mo;
  mo.max_iterations = c.precoder_max_iterations;
  return std::shared_ptr<Precoder>(make_precoder(c.precoder, mo));
}

/// A progress line on a terminal (stderr), nothing otherwise.
class Progress {
 public:
  Progress() : tty_(isatty(STDERR_FILENO) != 0) {}
  void show(const std::string& line) {
    if (tty_) std::fprintf(stderr, "\r%-100s", line.c_str());
  }
  ~Progress() {
    if (tty_) std::fprintf(stderr, "\n");
  }

 private:
  bool tty_;
};

// The precoding codebook size stored in a checkpoint archive (0: movement actions only).
int checkpoint_codebook(torch::serialize::InputArchive& ar) {
  torch::Tensor cb;
  return ar.try_read("codebook", cb) ? static_cast<int>(cb.item<std::int64_t>()) : 0;
}

/// One agent per UAV, saved and loaded as one archive.
struct Team {
  std::vector<std::unique_ptr<SacAgent>> agents;
  int codebook = 0;  ///< precoding codebook size of coupled runs (0: movement actions only)
  Team(const SacConfig& sc, int uavs, int codebook_size = 0) : codebook(codebook_size) {
    for (int k = 0; k < uavs; ++k) agents.push_back(std::make_unique<SacAgent>(sc));
  }
  /// Every agent's action for the swarm at `positions` (greedy or sampled); `tok` is scratch.
  std::vector<int> act(const Scenario& sc, const std::vector<Vec2>& positions, bool greedy,
                       torch::Generator& gen, TokenMatrix& tok) {
    const SwarmState s = swarm_state(sc, positions);
    std::vector<int> actions;
    for (std::size_t k = 0; k < agents.size(); ++k) {
      encode_observation(s, static_cast<int>(k), tok);
      actions.push_back(agents[k]->act(tok, greedy, gen));
    }
    return actions;
  }
  void save(const fs::path& path, std::int64_t episode, const std::vector<ReplayBuffer>* buffers) {
    torch::serialize::OutputArchive ar;
    for (std::size_t k = 0; k < agents.size(); ++k) {
      torch::serialize::OutputArchive sub;
      agents[k]->save(sub);
      ar.write("agent" + std::to_string(k), sub);
    }
    // One buffer per agent (ISAC) or one shared by all (MASAC).
    for (std::size_t k = 0; buffers && k < buffers->size(); ++k) {
      torch::serialize::OutputArchive b;
      (*buffers)[k].save(b);
      ar.write("buffer" + std::to_string(k), b);
    }
    ar.write("episode", torch::tensor(episode));
    ar.write("agents", torch::tensor(static_cast<std::int64_t>(agents.size())));
    ar.write("codebook", torch::tensor(static_cast<std::int64_t>(codebook)));
    const fs::path tmp = path.string() + ".tmp";
    ar.save_to(tmp.string());
    fs::rename(tmp, path);
  }
  /// Returns the episode counter stored in the file.
  std::int64_t load(const fs::path& path, std::vector<ReplayBuffer>* buffers) {
    torch::serialize::InputArchive ar;
    ar.load_from(path.string());
    return load(ar, path, buffers);
  }
  /// The same from an archive already read from `path` (named in the messages).
  std::int64_t load(torch::serialize::InputArchive& ar, const fs::path& path,
                    std::vector<ReplayBuffer>* buffers) {
    torch::Tensor n;
    const int stored_codebook = checkpoint_codebook(ar);
    if (stored_codebook != codebook)
      throw std::runtime_error(path.string() +
                               (stored_codebook > 0
                                    ? ": a coupled checkpoint (movement x precoding codebook "
                                      "actions), not a movement-only run's"
                                    : ": a movement-only checkpoint, not a coupled run's"));
    ar.read("agents", n);
    if (n.item<std::int64_t>() != static_cast<std::int64_t>(agents.size()))
      throw std::runtime_error(path.string() + ": has " + std::to_string(n.item<std::int64_t>()) +
                               " agents, the scenario has " + std::to_string(agents.size()) +
                               " UAVs");
    for (std::size_t k = 0; k < agents.size(); ++k) {
      torch::serialize::InputArchive sub;
      ar.read("agent" + std::to_string(k), sub);
      agents[k]->load(sub);
    }
    for (std::size_t k = 0; buffers && k < buffers->size(); ++k) {
      torch::serialize::InputArchive b;
      if (ar.try_read("buffer" + std::to_string(k), b)) (*buffers)[k].load(b);
    }
    torch::Tensor e;
    ar.read("episode", e);
    return e.item<std::int64_t>();
  }
};

std::vector<fs::path> dataset_files(const fs::path& out) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("dataset", 0) == 0 && e.path().extension() == ".jsonl") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

Transition to_transition(int episode, std::uint64_t seed, const std::vector<Vec2>& before,
                         const StepResult& r, const std::string& source) {
  Transition t;
  t.episode = episode;
  t.seed = seed;
  t.slot = r.slot;
  t.positions = before;
  t.next_positions = r.positions;
  for (const auto& a : r.actions) t.actions.push_back(a.index);
  t.rewards = r.rewards;
  t.done = r.done;
  t.r_sr = r.r_sr;
  t.objective = r.objective;
  for (const double e : r.energy_j) t.energy_j += e;
  t.precode_status = std::string(to_string(r.precode.status));
  t.source = source;
  return t;
}

void set_threads(const TrainConfig& c) {
  // OpenBLAS (LibTorch's BLAS on Debian) starts its own thread pool at load time; with
  // LibTorch's threads on top, 2 cores are oversubscribed (measured: a distillation update
  // 25 % slower). Its pool follows the configured thread count when the library is present.
  set_blas_threads(c.threads);
  torch::set_num_threads(c.threads);
  torch::manual_seed(c.seed);
}

}  // namespace

void collect(const TrainConfig& c, std::ostream& log, int shard, int shards) {
  if (shards < 1 || shard < 0 || shard >= shards)
    throw std::invalid_argument("collect: shard must be in 0..shards-1");
  const Scenario sc = load_scenario(c);
  const int K = static_cast<int>(sc.uavs.size());
  fs::create_directories(c.out);
  std::string suffix;  // (not "-" + to_string: GCC 12's -Wrestrict false positive)
  if (shards > 1) suffix = std::string("-").append(std::to_string(shard));
  const fs::path path = fs::path(c.out) / ("dataset" + suffix + ".jsonl");
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  std::ofstream llm_log;
  const std::string source = c.expert == "llm" ? "llm:" + c.llm.model : "heuristic";
  write_dataset_header(out, {sc.name, source, c.precoder, K});
  HeuristicExpert heuristic(sc);
  std::unique_ptr<LlmExpert> llm;
  if (c.expert == "llm") {
    llm = std::make_unique<LlmExpert>(sc, c.llm);
    llm_log.open(fs::path(c.out) / ("llm-log" + suffix + ".jsonl"), std::ios::trunc);
  }
  const ActionSpace space(sc.params);
  Environment env(sc, reward_precoder(c));
  Progress progress;
  const auto t0 = Clock::now();
  int done_eps = 0, fallbacks = 0;
  for (int e = shard; e < c.expert_episodes; e += shards) {
    const std::uint64_t seed = c.expert_seed_base + static_cast<std::uint64_t>(e);
    env.reset(seed);
    double ret = 0.0;
    while (!env.done()) {
      const int slot = env.state().slot;
      const std::vector<Vec2> before = env.state().uav_positions;
      std::vector<int> actions;
      if (llm) {
        const auto d = llm->act(before, slot);
        actions = d.actions;
        fallbacks += d.fallback ? 1 : 0;
        llm_log << nlohmann::json{{"episode", e},
                                  {"slot", slot},
                                  {"prompt_sha256", d.prompt_sha256},
                                  {"reasoning", d.reasoning},
                                  {"answer", d.answer},
                                  {"actions", d.actions},
                                  {"attempts", d.attempts},
                                  {"cached", d.cached},
                                  {"fallback", d.fallback},
                                  {"error", d.error}}
                       .dump()
                << "\n";
      } else {
        actions = heuristic.act(before);
      }
      // Exploration around the expert: per UAV and slot, a uniform random action with
      // probability epsilon (keyed stream, so a dataset is reproducible).
      for (int k = 0; k < K; ++k) {
        Rng rng = Rng::keyed({0x434f4c4c /* "COLL" */, seed, static_cast<std::uint64_t>(slot),
                              static_cast<std::uint64_t>(k)});
        if (rng.uniform() < c.expert_epsilon)
          actions[static_cast<std::size_t>(k)] =
              static_cast<int>(rng.uniform_int(0, space.size() - 1));
      }
      const StepResult r = env.step(actions);
      write_transition(out, to_transition(e, seed, before, r, source));
      for (const double x : r.rewards) ret += x / K;
      char line[160];
      std::snprintf(line, sizeof line, "collect episode %d/%d slot %d/%d  %.1f s", e + 1,
                    c.expert_episodes, r.slot + 1, sc.params.slots, secs_since(t0));
      progress.show(line);
    }
    out.flush();
    ++done_eps;
    log << "collect: episode " << e << " (seed " << seed << ") return " << ret << ", "
        << secs_since(t0) << " s\n";
  }
  log << "collect: " << done_eps << " episodes -> " << path.string();
  if (llm) log << " (" << fallbacks << " decisions fell back to the heuristic)";
  log << "\n";
}

void distill(const TrainConfig& c, std::ostream& log) {
  set_threads(c);
  const Scenario sc = load_scenario(c);
  const int K = static_cast<int>(sc.uavs.size());
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  const auto files = dataset_files(c.out);
  if (files.empty())
    throw std::runtime_error("distill: no dataset*.jsonl under " + c.out + " (run collect)");
  std::vector<Transition> rows;
  for (const auto& f : files) {
    auto part = read_dataset(f, nullptr, K);
    rows.insert(rows.end(), std::make_move_iterator(part.begin()),
                std::make_move_iterator(part.end()));
  }
  const std::size_t total = rows.size();
  std::vector<ReplayBuffer> data;
  for (int k = 0; k < K; ++k)
    data.emplace_back(static_cast<int>(std::max<std::size_t>(total, 1)), n, kTokenFeatures);
  for (const auto& t : rows) push_transitions(sc, t, data);
  log << "distill: " << total << " slots x " << K << " UAVs from " << files.size() << " file(s)\n";
  Team team(c.sac, K);
  std::mt19937_64 rng(c.seed);
  std::ofstream csv(fs::path(c.out) / "distill.csv", std::ios::trunc);
  csv << "update,agent,q_loss,cql,actor_loss,entropy,agreement,alpha\n";
  Progress progress;
  const auto t0 = Clock::now();
  for (int u = 0; u < c.distill_updates; ++u) {
    double agree = 0.0;
    for (int k = 0; k < K; ++k) {
      const auto st = team.agents[static_cast<std::size_t>(k)]->update(
          data[static_cast<std::size_t>(k)].sample(c.distill_batch, rng), c.cql_beta, false);
      csv << u << "," << k << "," << st.q_loss << "," << st.cql << "," << st.actor_loss << ","
          << st.entropy << "," << st.agreement << "," << st.alpha << "\n";
      agree += st.agreement / K;
    }
    char line[160];
    std::snprintf(line, sizeof line, "distill update %d/%d  agreement %.2f  %.1f s", u + 1,
                  c.distill_updates, agree, secs_since(t0));
    progress.show(line);
    if ((u + 1) % 50 == 0 || u + 1 == c.distill_updates)
      log << "distill: update " << u + 1 << " agreement with the expert " << agree << ", "
          << secs_since(t0) << " s\n";
  }
  team.save(fs::path(c.out) / "distilled.pt", 0, nullptr);
  log << "distill: wrote " << (fs::path(c.out) / "distilled.pt").string() << " in "
      << secs_since(t0) << " s\n";
}

namespace {

// Sets each UAV's codebook entry and returns the movement actions of joint actions.
std::vector<int> split_coupled(const std::vector<int>& joint, CodebookPrecoder& codebook) {
  std::vector<int> moves, entries;
  for (const int j : joint) {
    moves.push_back(j / kCodebookSize);
    entries.push_back(j % kCodebookSize);
  }
  codebook.set_choices(entries);
  return moves;
}

bool is_coupled(const std::string& run) { return run == "isac-coupled" || run == "masac-coupled"; }

// Coupled runs act over movement x codebook: joint = movement * kCodebookSize + entry.
SacConfig coupled_sac(const TrainConfig& c, const Scenario& sc) {
  SacConfig s = c.sac;
  s.actor.actions = ActionSpace(sc.params).size() * kCodebookSize;
  s.critic.actions = s.actor.actions;
  return s;
}

}  // namespace

void adapt(const TrainConfig& c, const std::string& run, std::ostream& log) {
  if (run != "guided" && run != "scratch" && run != "masac" && !is_coupled(run))
    throw std::invalid_argument(
        "adapt: run must be guided, scratch, masac, isac-coupled or masac-coupled");
  // masac (the paper's MASAC-S2DC): from random networks like scratch, but every UAV's
  // transitions go into one replay buffer that all agents sample (shared experience; the
  // ego-centric tokens carry each UAV's own capacity and coverage).
  // isac-coupled / masac-coupled (the paper's ISAC and MASAC): from random networks, each agent
  // also picks its UAV's precoding from the codebook (hetuav/codebook.hpp); no S2DC in the loop.
  const bool shared = run == "masac" || run == "masac-coupled";
  const bool coupled = is_coupled(run);
  set_threads(c);
  const Scenario sc = load_scenario(c);
  const int K = static_cast<int>(sc.uavs.size());
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  const fs::path dir = fs::path(c.out) / run;
  fs::create_directories(dir);
  const fs::path ckpt = dir / "checkpoint.pt";
  Team team(coupled ? coupled_sac(c, sc) : c.sac, K, coupled ? kCodebookSize : 0);
  std::vector<ReplayBuffer> buffers;
  if (shared)
    buffers.emplace_back(c.buffer * K, n, kTokenFeatures);  // same total memory as K buffers
  else
    for (int k = 0; k < K; ++k) buffers.emplace_back(c.buffer, n, kTokenFeatures);
  std::int64_t start = 0;
  const bool resume = fs::exists(ckpt);
  if (resume) {
    start = team.load(ckpt, &buffers);
    log << "adapt " << run << ": resuming at episode " << start << " from " << ckpt.string()
        << "\n";
  } else if (run == "guided") {
    const fs::path d = fs::path(c.out) / "distilled.pt";
    if (!fs::exists(d))
      throw std::runtime_error("adapt guided: " + d.string() + " missing (run distill)");
    team.load(d, nullptr);
  }
  std::ofstream csv(dir / "adapt.csv", resume ? std::ios::app : std::ios::trunc);
  if (!resume)
    csv << "episode,seed,reward,cumulative_secrecy_bps_hz,energy_j,collisions,out_of_area,alpha,"
           "entropy,q_loss,wall_s\n";
  const auto codebook = std::make_shared<CodebookPrecoder>();
  Environment env(sc, coupled ? std::shared_ptr<Precoder>(codebook) : reward_precoder(c));
  // Streams keyed by the episode we start at, so a resumed run does not replay episode 0's draws.
  const std::uint64_t run_key = run == "guided"         ? 1
                                : run == "scratch"      ? 2
                                : run == "masac"        ? 3
                                : run == "isac-coupled" ? 4
                                                        : 5;
  torch::Generator gen = at::detail::createCPUGenerator(
      c.seed * 7919 + run_key + static_cast<std::uint64_t>(start) * 1000003);
  std::mt19937_64 rng(c.seed * 104729 + static_cast<std::uint64_t>(start));
  Progress progress;
  const auto t0 = Clock::now();
  TokenMatrix tok;
  for (std::int64_t e = start; e < c.adapt_episodes; ++e) {
    const auto te = Clock::now();
    const std::uint64_t seed = c.adapt_seed_base + static_cast<std::uint64_t>(e);
    env.reset(seed);
    double ent = 0.0, qloss = 0.0;
    int updates = 0;
    while (!env.done()) {
      const std::vector<Vec2> before = env.state().uav_positions;
      const std::vector<int> actions = team.act(sc, before, false, gen, tok);
      // Coupled agents act over movement x codebook: the environment gets the movements, the
      // replay buffer the joint actions the agents chose.
      const StepResult r = env.step(coupled ? split_coupled(actions, *codebook) : actions);
      Transition tr = to_transition(static_cast<int>(e), seed, before, r, run);
      if (coupled) tr.actions = actions;
      push_transitions(sc, tr, buffers);
      if (buffers[0].size() >= c.adapt_batch) {
        for (int u = 0; u < c.updates_per_slot; ++u)
          for (int k = 0; k < K; ++k) {
            const auto& buf = buffers[shared ? 0 : static_cast<std::size_t>(k)];
            const auto st = team.agents[static_cast<std::size_t>(k)]->update(
                buf.sample(c.adapt_batch, rng), 0.0, true);
            ent += st.entropy;
            qloss += st.q_loss;
            ++updates;
          }
      }
      char line[160];
      std::snprintf(line, sizeof line, "adapt %s episode %lld/%d slot %d/%d  %.1f s", run.c_str(),
                    static_cast<long long>(e + 1), c.adapt_episodes, r.slot + 1, sc.params.slots,
                    secs_since(t0));
      progress.show(line);
    }
    const auto& T = env.totals();
    double alpha = 0.0;
    for (const auto& a : team.agents) alpha += a->alpha() / K;
    csv << e << "," << seed << "," << T.reward << "," << T.cumulative_secrecy << "," << T.energy_j
        << "," << T.collisions << "," << T.out_of_area << "," << alpha << ","
        << (updates ? ent / updates : 0.0) << "," << (updates ? qloss / updates : 0.0) << ","
        << secs_since(te) << "\n";
    csv.flush();
    log << "adapt " << run << ": episode " << e << " reward " << T.reward << " secrecy "
        << T.cumulative_secrecy << " energy " << T.energy_j << " alpha " << alpha << ", "
        << secs_since(te) << " s\n";
    if ((e + 1) % c.checkpoint_every == 0 || e + 1 == c.adapt_episodes)
      team.save(ckpt, e + 1, &buffers);
  }
  if (!fs::exists(ckpt)) team.save(ckpt, start, &buffers);
}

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
  Team team(codebook ? coupled_sac(c, sc) : c.sac, K, codebook);
  team.load(ar, checkpoint, nullptr);
  api::PolicyExport p;
  p.codebook = codebook;
  p.name = name;
  p.version = c.policy_version;
  p.scenario = sc.name;
  p.speed_levels_mps = ActionSpace(sc.params).speed_levels();
  for (int k = 0; k < K; ++k) {
    p.uav_agent.push_back(k);
    p.agents.push_back(to_actor_weights(team.agents[static_cast<std::size_t>(k)]->actor()));
  }
  p.recipe = to_json(c);
  p.recipe["checkpoint"] = checkpoint.filename().string();
  // Test vectors: each agent's observation at the start and after a few random moves, plus a
  // smaller swarm view (fewer GTs and Eves): the engine must agree on any entity count.
  std::mt19937_64 rng(c.seed);
  std::uniform_real_distribution<double> U(0.0, sc.params.area_m);
  torch::NoGradGuard ng;
  for (int k = 0; k < K; ++k) {
    for (int v = 0; v < 3; ++v) {
      std::vector<Vec2> pos;
      for (const auto& u : sc.uavs) pos.push_back(v == 0 ? u.position : Vec2(U(rng), U(rng)));
      SwarmState s = swarm_state(sc, pos);
      if (v == 2) {
        s.gts.resize(std::min<std::size_t>(s.gts.size(), 5));
        s.eves.resize(std::min<std::size_t>(s.eves.size(), 1));
      }
      api::PolicyExport::TestVector tv;
      tv.agent = k;
      encode_observation(s, k, tv.tokens);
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
  log << "export: " << manifest.string() << " (" << K << " agents, test vectors verified)\n";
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
  run({"expert", "hover", "random"}, "");
  merge_eval(c, policies, log);
}

}  // namespace hetuav::train

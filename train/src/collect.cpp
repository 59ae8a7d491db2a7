// Stage 1: expert episodes (the heuristic or an LLM) into the dataset files.
#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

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

}  // namespace hetuav::train

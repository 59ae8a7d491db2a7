// Stage 3: online ISAC (guided, scratch, MASAC and the coupled baselines) from the team.
#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

namespace {

// Where a run's networks start: guided from the distilled team, finetune from the DAgger
// student selected on the selection seeds (dagger/best.pt); the others from random networks.
fs::path initial_checkpoint(const TrainConfig& c, const std::string& run) {
  const fs::path f = run == "guided"     ? fs::path(c.out) / "distilled.pt"
                     : run == "finetune" ? fs::path(c.out) / "dagger" / "best.pt"
                                         : fs::path();
  if (!f.empty() && !fs::exists(f))
    throw std::runtime_error("adapt " + run + ": " + f.string() + " missing (run " +
                             (run == "guided" ? "distill" : "dagger") + ")");
  return f;
}

TokenVersion stored_layout(const fs::path& checkpoint) {
  torch::serialize::InputArchive ar;
  ar.load_from(checkpoint.string());
  return checkpoint_observation(ar);
}

struct OnlineRun {
  Team team;
  std::vector<ReplayBuffer> buffers;
  TokenLayout layout;
  std::int64_t start = 0;  ///< the first episode to play
};

// The run's team and replay buffers: resumed from its checkpoint, else from the stage it
// continues (initial_checkpoint), else random networks.
OnlineRun start_run(const TrainConfig& c, const std::string& run, const Scenario& sc,
                    const fs::path& ckpt, std::ostream& log) {
  const bool shared = run == "masac" || run == "masac-coupled";
  const bool coupled = is_coupled(run);
  const int K = static_cast<int>(sc.uavs.size());
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  const bool resume = fs::exists(ckpt);
  const fs::path init = resume ? fs::path() : initial_checkpoint(c, run);
  // The token layout is the starting team's (a DAgger student may read v2).
  const TokenVersion version =
      resume ? stored_layout(ckpt) : (init.empty() ? TokenVersion::kV1 : stored_layout(init));
  OnlineRun o{Team(coupled ? coupled_sac(c, sc) : c.sac, K, coupled ? kCodebookSize : 0, version),
              {},
              TokenLayout::of(version, sc.params)};
  const int F = o.layout.features();
  if (shared)
    o.buffers.emplace_back(c.buffer * K, n, F);  // same total memory as K buffers
  else
    for (int k = 0; k < K; ++k) o.buffers.emplace_back(c.buffer, n, F);
  if (resume) {
    o.start = o.team.load(ckpt, &o.buffers);
    log << "adapt " << run << ": resuming at episode " << o.start << " from " << ckpt.string()
        << "\n";
  } else if (!init.empty()) {
    o.team.load(init, nullptr);
    // A DAgger student's team never learned its temperature or used its optimisers: this run's
    // settings apply (the guided run keeps the distillation's, as the paper's recipe does).
    if (run == "finetune")
      for (auto& a : o.team.agents) a->restart_learning();
    log << "adapt " << run << ": from " << init.string() << " (" << o.layout.name() << ")\n";
  }
  return o;
}

}  // namespace

void adapt(const TrainConfig& c, const std::string& run, std::ostream& log) {
  if (run != "guided" && run != "scratch" && run != "masac" && run != "finetune" &&
      !is_coupled(run))
    throw std::invalid_argument(
        "adapt: run must be guided, finetune, scratch, masac, isac-coupled or masac-coupled");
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
  const fs::path dir = fs::path(c.out) / run;
  fs::create_directories(dir);
  const fs::path ckpt = dir / "checkpoint.pt";
  const bool resume = fs::exists(ckpt);
  OnlineRun o = start_run(c, run, sc, ckpt, log);
  Team& team = o.team;
  std::vector<ReplayBuffer>& buffers = o.buffers;
  const TokenLayout& layout = o.layout;
  const std::int64_t start = o.start;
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
                                : run == "finetune"     ? 6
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
      const std::vector<int> previous = env.state().previous_moves;
      const std::vector<int> actions = team.act(sc, before, false, gen, tok, previous);
      // Coupled agents act over movement x codebook: the environment gets the movements, the
      // replay buffer the joint actions the agents chose.
      const StepResult r = env.step(coupled ? split_coupled(actions, *codebook) : actions);
      Transition tr = to_transition(static_cast<int>(e), seed, before, r, run);
      if (coupled) tr.actions = actions;
      tr.previous_actions = previous;
      push_transitions(sc, tr, buffers, layout);
      // The first episodes of a run from a trained actor train the critics only: a random
      // critic's gradient would otherwise undo what the actor knows.
      const bool actor_learns = e >= c.critic_warmup_episodes;
      if (buffers[0].size() >= c.adapt_batch) {
        for (int u = 0; u < c.updates_per_slot; ++u)
          for (int k = 0; k < K; ++k) {
            const auto& buf = buffers[shared ? 0 : static_cast<std::size_t>(k)];
            const auto st = team.agents[static_cast<std::size_t>(k)]->update(
                buf.sample(c.adapt_batch, rng), 0.0, true, actor_learns);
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

}  // namespace hetuav::train

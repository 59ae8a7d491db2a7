// Stage 3: online ISAC (guided, scratch, MASAC and the coupled baselines) from the team.
#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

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

}  // namespace hetuav::train

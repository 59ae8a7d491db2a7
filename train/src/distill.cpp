// Stage 2: conservative distillation of the experts' dataset into the team.
#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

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

}  // namespace hetuav::train

// Stage: the candidate teachers measured on their own episodes (greedy from the scenario's start,
// rewards from the configured precoder on teachers.seeds), so that DAgger learns from the
// strongest and the note can say which one each policy learned from.
#include <iomanip>
#include <sstream>

#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

namespace {

struct TeacherScore {
  std::string name;
  std::vector<double> rewards;
  double secrecy = 0.0, energy = 0.0, ms_per_decision = 0.0;
  int out_of_area = 0, collisions = 0;
  double mean() const {
    double m = 0.0;
    for (const double r : rewards) m += r / static_cast<double>(rewards.size());
    return m;
  }
};

TeacherScore score(const TrainConfig& c, const Scenario& sc, const TeacherSpec& spec,
                   Progress& progress) {
  TeacherScore s;
  s.name = spec.describe();
  const Teacher teacher = make_teacher(spec, sc);
  Environment env(sc, reward_precoder(c));
  double decide_s = 0.0;
  int decisions = 0;
  for (const std::uint64_t seed : c.teacher_seeds) {
    env.reset(seed);
    while (!env.done()) {
      const auto t = Clock::now();
      const std::vector<int> a = teacher(env.state().uav_positions);
      decide_s += secs_since(t);
      ++decisions;
      const StepResult r = env.step(a);
      progress.show("teachers: " + s.name + " seed " + std::to_string(seed) + " slot " +
                    std::to_string(r.slot + 1));
    }
    const auto& T = env.totals();
    s.rewards.push_back(T.reward);
    const auto n = static_cast<double>(c.teacher_seeds.size());
    s.secrecy += T.cumulative_secrecy / n;
    s.energy += T.energy_j / n;
    s.out_of_area += T.out_of_area;
    s.collisions += T.collisions;
  }
  s.ms_per_decision = 1e3 * decide_s / std::max(decisions, 1);
  return s;
}

}  // namespace

void measure_teachers(const TrainConfig& c, std::ostream& log) {
  const Scenario sc = load_scenario(c);
  const fs::path dir = fs::path(c.out) / "teachers";
  fs::create_directories(dir);
  std::vector<TeacherScore> scores;
  Progress progress;
  for (const auto& spec : c.teacher_candidates) {
    scores.push_back(score(c, sc, spec, progress));
    log << "teachers: " << scores.back().name << " mean reward " << scores.back().mean() << "\n";
  }
  std::ostringstream md;
  md << "Teachers on " << sc.name << ", seeds";
  for (const auto s : c.teacher_seeds) md << " " << s;
  md << ", precoder " << c.precoder << " (" << c.precoder_max_iterations << " iterations)\n\n"
     << "| teacher | mean reward | rewards | cumulative secrecy | energy (J) | out-of-area | "
        "collisions | ms per decision |\n|---|---|---|---|---|---|---|---|\n";
  nlohmann::json js = nlohmann::json::array();
  std::size_t best = 0;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    const auto& s = scores[i];
    if (s.mean() > scores[best].mean()) best = i;
    md << "| " << s.name << " | " << std::fixed << std::setprecision(2) << s.mean() << " |";
    for (const double r : s.rewards) md << " " << r;
    md << " | " << s.secrecy << " | " << std::setprecision(0) << s.energy << " | " << s.out_of_area
       << " | " << s.collisions << " | " << std::setprecision(1) << s.ms_per_decision << " |\n";
    js.push_back({{"teacher", s.name},
                  {"spec", teacher_json(c.teacher_candidates[i])},
                  {"mean_reward", s.mean()},
                  {"rewards", s.rewards},
                  {"cumulative_secrecy", s.secrecy},
                  {"energy_j", s.energy},
                  {"out_of_area", s.out_of_area},
                  {"collisions", s.collisions},
                  {"ms_per_decision", s.ms_per_decision}});
  }
  if (!scores.empty()) md << "\nStrongest: " << scores[best].name << "\n";
  std::ofstream(dir / "summary.md") << md.str();
  std::ofstream(dir / "summary.json") << js.dump(2) << "\n";
  log << md.str();
}

}  // namespace hetuav::train

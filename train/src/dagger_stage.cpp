// Stage: DAgger from a planner teacher into the team's actors (dagger.hpp has the pieces).
#include <optional>

#include "hetuav/train/dagger.hpp"
#include "stages.hpp"

namespace hetuav::train {

using namespace detail;

namespace {

// The configured teacher; "best": the strongest of the teachers stage's summary.
TeacherSpec resolve_teacher(const TrainConfig& c) {
  if (c.teacher.planner != "best") return c.teacher;
  const fs::path f = fs::path(c.out) / "teachers" / "summary.json";
  std::ifstream in(f);
  if (!in) throw std::runtime_error("dagger: teacher best needs " + f.string() + " (run teachers)");
  const auto rows = nlohmann::json::parse(in);
  const nlohmann::json* best = nullptr;
  for (const auto& r : rows)
    if (r.at("mean_reward").is_number() &&
        (!best || r.at("mean_reward").get<double>() > best->at("mean_reward").get<double>()))
      best = &r;
  if (!best) throw std::runtime_error("dagger: " + f.string() + " lists no teacher");
  const TeacherSpec spec = teacher_from_json(best->at("spec"), f.string());
  spec.validate();
  return spec;
}

/// The team's greedy choice among the allowed moves (the student of the rollouts).
Chooser greedy_student(const Scenario& sc, Team& team) {
  return [&sc, &team, layout = TokenLayout::of(team.observation, sc.params),
          gen = at::detail::createCPUGenerator(0), tok = TokenMatrix()](
             std::size_t k, const std::vector<Vec2>& pos, const std::vector<int>& previous,
             const std::vector<char>& mask) mutable {
    encode_observation(swarm_state(sc, pos, previous), static_cast<int>(k), tok, layout);
    return team.agents[k]->act(tok, true, gen, &mask);
  };
}

struct Round {
  double beta = 0.0;
  int new_states = 0;
  double on_policy_agreement = -1.0;  ///< before training, on the round's new states (held out)
  ImitationStats train;
  double greedy_agreement = 0.0;  ///< along the greedy path from the scenario's start
  double reward = 0.0;            ///< the greedy student's mean episode reward (select seeds)
  double teacher_s = 0.0, train_s = 0.0;
};

std::vector<ImitationSet> empty_sets(const Scenario& sc, TokenVersion layout) {
  const int n = static_cast<int>(sc.uavs.size() + sc.gts.size() + sc.eves.size());
  return std::vector<ImitationSet>(sc.uavs.size(), ImitationSet(n, ActionSpace(sc.params).size(),
                                                                TokenLayout{layout}.features()));
}

double mean_agreement(Team& team, const std::vector<ImitationSet>& sets) {
  double a = 0.0;
  for (std::size_t k = 0; k < sets.size(); ++k)
    a += imitation_agreement(team.agents[k]->actor(), sets[k]) / static_cast<double>(sets.size());
  return a;
}

// Written through a temporary file and a rename, like the checkpoints.
void write_json(const fs::path& path, const nlohmann::json& j) {
  const fs::path tmp = path.string() + ".tmp";
  std::ofstream(tmp) << j.dump() << "\n";
  fs::rename(tmp, path);
}

// The labelled states with the number of rounds they hold (checked against the checkpoint's).
void save_data(const fs::path& path, const std::vector<ImitationSet>& data, int rounds) {
  torch::serialize::OutputArchive ar;
  ar.write("rounds", torch::tensor(static_cast<std::int64_t>(rounds)));
  for (std::size_t k = 0; k < data.size(); ++k) {
    torch::serialize::OutputArchive sub;
    data[k].save(sub);
    ar.write("uav" + std::to_string(k), sub);
  }
  const fs::path tmp = path.string() + ".tmp";
  ar.save_to(tmp.string());
  fs::rename(tmp, path);
}

int load_data(const fs::path& path, std::vector<ImitationSet>& data) {
  torch::serialize::InputArchive ar;
  ar.load_from(path.string());
  torch::Tensor rounds;
  ar.read("rounds", rounds);
  for (std::size_t k = 0; k < data.size(); ++k) {
    torch::serialize::InputArchive sub;
    ar.read("uav" + std::to_string(k), sub);
    const ImitationSet shape = data[k];
    data[k].load(sub);
    if (data[k].tokens != shape.tokens || data[k].moves != shape.moves)
      throw std::runtime_error(path.string() + ": labelled states of another scenario");
    if (data[k].features != shape.features)
      throw std::runtime_error(path.string() + ": labelled states in another token layout");
  }
  return static_cast<int>(rounds.item<std::int64_t>());
}

// Resumes team and labelled states from the run's files; throws when they disagree (a run
// stopped between writing them). Returns the next round.
int resume_run(const fs::path& dir, Team& team, std::vector<ImitationSet>& data) {
  const int start = static_cast<int>(team.load(dir / "checkpoint.pt", nullptr));
  const int held = load_data(dir / "data.pt", data);
  if (held != start)
    throw std::runtime_error(dir.string() + ": data.pt holds " + std::to_string(held) +
                             " rounds, checkpoint.pt " + std::to_string(start) +
                             " (stopped while saving): remove the directory to start again");
  return start;
}

// The selected round so far: best.json when best.pt holds that round, else none.
std::optional<nlohmann::json> resume_best(const fs::path& dir, const TrainConfig& c, int K) {
  std::ifstream b(dir / "best.json");
  if (!b || !fs::exists(dir / "best.pt")) return std::nullopt;
  const auto best = nlohmann::json::parse(b);
  Team held(c.sac, K, 0, c.dagger_observation);
  if (held.load(dir / "best.pt", nullptr) != best.at("round").get<int>() + 1) return std::nullopt;
  return best;
}

// The teacher is fixed for a run: its full form is kept and a resume with another is refused.
void keep_teacher(const fs::path& dir, const TeacherSpec& spec, bool resume) {
  const nlohmann::json mine = {{"teacher", spec.describe()}, {"spec", teacher_json(spec)}};
  if (std::ifstream in(dir / "teacher.json"); resume && in) {
    const auto kept = nlohmann::json::parse(in);
    if (kept.value("spec", nlohmann::json()) != mine["spec"])
      throw std::runtime_error("dagger: this run learned from " + kept.value("teacher", "?") +
                               ", the configuration names " + spec.describe());
  }
  write_json(dir / "teacher.json", mine);
}

// The greedy team's mean episode reward on the selection seeds (0 when there are none).
double greedy_reward(const TrainConfig& c, const Scenario& sc, Team& team) {
  if (c.dagger_select_seeds.empty()) return 0.0;
  Environment env(sc, reward_precoder(c));
  torch::Generator gen = at::detail::createCPUGenerator(0);
  TokenMatrix tok;
  double sum = 0.0;
  for (const std::uint64_t seed : c.dagger_select_seeds) {
    env.reset(seed);
    while (!env.done())
      env.step(team.act(sc, env.state().uav_positions, true, gen, tok, env.state().previous_moves));
    sum += env.totals().reward;
  }
  return sum / static_cast<double>(c.dagger_select_seeds.size());
}

// The actors on the aggregate: one per UAV on its own labels, or (shared) agent 0's on every
// UAV's labels, copied to the others.
void train_actors(const TrainConfig& c, Team& team,
                  std::vector<std::unique_ptr<torch::optim::Adam>>& opts,
                  const std::vector<ImitationSet>& data, int round, std::mt19937_64& rng,
                  Progress& progress, ImitationStats& stats) {
  ImitationSet all;
  if (c.dagger_shared_actor) {
    all = data[0];
    for (std::size_t k = 1; k < data.size(); ++k) all.append(data[k]);
  }
  const std::size_t nets = c.dagger_shared_actor ? 1 : data.size();
  for (std::size_t k = 0; k < nets; ++k) {
    const ImitationSet& d = c.dagger_shared_actor ? all : data[k];
    char line[160];
    std::snprintf(line, sizeof line, "dagger round %d/%d training actor %zu/%zu on %d states",
                  round + 1, c.dagger_iterations, k + 1, nets, d.size());
    progress.show(line);
    const ImitationStats s = imitation_epochs(team.agents[k]->actor(), *opts[k], d, c.dagger_epochs,
                                              c.dagger_batch, rng, c.sac.grad_clip);
    stats.loss += s.loss / static_cast<double>(nets);
    stats.agreement += s.agreement / static_cast<double>(nets);
  }
  if (c.dagger_shared_actor)
    for (std::size_t k = 1; k < team.agents.size(); ++k)
      hard_update(team.agents[k]->actor(), team.agents[0]->actor());
}

// One round: rollouts of the mixture labelled by the teacher, their agreement with the student
// before it trains on them, aggregation, training, and the greedy path from the start.
Round play_round(const TrainConfig& c, const Scenario& sc, const Teacher& teacher, Team& team,
                 std::vector<std::unique_ptr<torch::optim::Adam>>& opts,
                 std::vector<ImitationSet>& data, int round, std::mt19937_64& rng,
                 Progress& progress) {
  Round r;
  r.beta = round == 0 ? 1.0 : c.dagger_beta * std::pow(c.dagger_beta_decay, round - 1);
  const Chooser student = greedy_student(sc, team);
  std::vector<ImitationSet> fresh = empty_sets(sc, team.observation);
  const TokenLayout layout = TokenLayout::of(team.observation, sc.params);
  auto t = Clock::now();
  for (int e = 0; e < c.dagger_episodes; ++e) {
    RolloutOptions o;
    o.beta = r.beta;
    o.epsilon = c.dagger_epsilon;
    o.start_jitter_m = c.dagger_jitter_m;
    o.layout = layout;
    o.seed = c.dagger_seed_base + 1000 * static_cast<std::uint64_t>(round) +
             static_cast<std::uint64_t>(e);
    r.new_states += rollout_and_label(sc, teacher, student, o, fresh);
    char line[160];
    std::snprintf(line, sizeof line, "dagger round %d/%d rollout %d/%d", round + 1,
                  c.dagger_iterations, e + 1, c.dagger_episodes);
    progress.show(line);
  }
  r.teacher_s = secs_since(t);
  if (round > 0) r.on_policy_agreement = mean_agreement(team, fresh);
  for (std::size_t k = 0; k < data.size(); ++k) data[k].append(fresh[k]);
  t = Clock::now();
  train_actors(c, team, opts, data, round, rng, progress, r.train);
  r.train_s = secs_since(t);
  std::vector<ImitationSet> path = empty_sets(sc, team.observation);
  RolloutOptions greedy;
  greedy.layout = layout;
  rollout_and_label(sc, teacher, greedy_student(sc, team), greedy, path);
  r.greedy_agreement = mean_agreement(team, path);
  r.reward = greedy_reward(c, sc, team);
  return r;
}

}  // namespace

void dagger(const TrainConfig& c, std::ostream& log) {
  set_threads(c);
  const Scenario sc = load_scenario(c);
  const int K = static_cast<int>(sc.uavs.size());
  const fs::path dir = fs::path(c.out) / "dagger";
  fs::create_directories(dir);
  Team team(c.sac, K, 0, c.dagger_observation);
  std::vector<ImitationSet> data = empty_sets(sc, c.dagger_observation);
  int start = 0;
  const bool resume = fs::exists(dir / "checkpoint.pt") && fs::exists(dir / "data.pt");
  if (resume) {
    start = resume_run(dir, team, data);
    log << "dagger: resuming at round " << start << " with " << data[0].size()
        << " labelled states per UAV\n";
  } else {
    // A fresh run: nothing of an earlier run in this directory may be taken for its own.
    for (const char* f : {"checkpoint.pt", "data.pt", "best.pt", "best.json", "teacher.json"})
      fs::remove(dir / f);
  }
  // Optimisers start afresh on a resume (the networks and the labelled states are restored).
  std::vector<std::unique_ptr<torch::optim::Adam>> opts;
  for (auto& a : team.agents)
    opts.push_back(std::make_unique<torch::optim::Adam>(a->actor()->parameters(),
                                                        torch::optim::AdamOptions(c.dagger_lr)));
  const TeacherSpec spec = resolve_teacher(c);
  const Teacher teacher = make_teacher(spec, sc);
  log << "dagger: teacher " << spec.describe() << "\n";
  keep_teacher(dir, spec, resume);
  std::ofstream csv(dir / "dagger.csv", resume ? std::ios::app : std::ios::trunc);
  if (!resume)
    csv << "round,beta,new_states,states,on_policy_agreement,train_loss,train_agreement,"
           "greedy_agreement,reward,teacher_s,train_s\n";
  std::optional<nlohmann::json> best = resume ? resume_best(dir, c, K) : std::nullopt;
  Progress progress;
  const auto t0 = Clock::now();
  for (int round = start; round < c.dagger_iterations; ++round) {
    std::mt19937_64 rng(c.seed * 15485863 + static_cast<std::uint64_t>(round));  // batch order
    const Round r = play_round(c, sc, teacher, team, opts, data, round, rng, progress);
    // Labelled states, then networks (a resume checks that they agree), then the selection.
    save_data(dir / "data.pt", data, round + 1);
    team.save(dir / "checkpoint.pt", round + 1, nullptr);
    if (!c.dagger_select_seeds.empty() && (!best || r.reward > best->at("reward").get<double>())) {
      team.save(dir / "best.pt", round + 1, nullptr);
      best =
          nlohmann::json{{"round", round}, {"reward", r.reward}, {"seeds", c.dagger_select_seeds}};
      write_json(dir / "best.json", *best);
    }
    csv << round << "," << r.beta << "," << r.new_states << "," << data[0].size() << ","
        << r.on_policy_agreement << "," << r.train.loss << "," << r.train.agreement << ","
        << r.greedy_agreement << "," << r.reward << "," << r.teacher_s << "," << r.train_s << "\n";
    csv.flush();
    log << "dagger: round " << round << " beta " << r.beta << ", " << data[0].size()
        << " states per UAV; agreement on the new states before training " << r.on_policy_agreement
        << ", in training " << r.train.agreement << ", along the greedy path " << r.greedy_agreement
        << "; greedy reward " << r.reward << "; loss " << r.train.loss << "; " << r.teacher_s
        << " s rollouts, " << r.train_s << " s training (" << secs_since(t0) << " s)\n";
  }
  if (!fs::exists(dir / "checkpoint.pt")) team.save(dir / "checkpoint.pt", start, nullptr);
}

}  // namespace hetuav::train

// The trainer's stages share these: clocks, the scenario and the reward's precoder, progress
// lines, a team's checkpoint, the dataset files, thread counts, and the coupled runs' joint
// actions. Private to train/src (one file per stage: collect, distill, adapt, export_eval).
#pragma once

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
#include "hetuav/planning/sca_planner.hpp"
#include "hetuav/policy/safe_actions.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/precoding/codebook.hpp"
#include "hetuav/runtime/blas_threads.hpp"
#include "hetuav/train/dagger.hpp"
#include "hetuav/train/llm_expert.hpp"
#include "hetuav/train/pipeline.hpp"
#include "hetuav/train/replay.hpp"

namespace hetuav::train::detail {

namespace fs = std::filesystem;

using Clock = std::chrono::steady_clock;
inline double secs_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

inline Scenario load_scenario(const TrainConfig& c) {
  return api::resolve_scenario(c.scenario, fs::path(HETUAV_SCENARIOS_DIR));
}

inline std::shared_ptr<Precoder> reward_precoder(const TrainConfig& c) {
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
inline int checkpoint_codebook(torch::serialize::InputArchive& ar) {
  torch::Tensor cb;
  return ar.try_read("codebook", cb) ? static_cast<int>(cb.item<std::int64_t>()) : 0;
}

// The token layout stored in a checkpoint archive (v1 when it names none; another value is a
// file of a newer trainer and refused).
inline TokenVersion checkpoint_observation(torch::serialize::InputArchive& ar) {
  torch::Tensor v;
  if (!ar.try_read("observation", v)) return TokenVersion::kV1;
  const std::int64_t version = v.item<std::int64_t>();
  if (version != 1 && version != 2)
    throw std::runtime_error("checkpoint: unknown token layout version " + std::to_string(version));
  return static_cast<TokenVersion>(version);
}

// The networks' input width set to the layout's (the actor's and the critics').
inline SacConfig with_layout(SacConfig sc, TokenVersion v) {
  sc.actor.features = sc.critic.features = TokenLayout{v}.features();
  return sc;
}

/// One agent per UAV, saved and loaded as one archive.
struct Team {
  std::vector<std::unique_ptr<SacAgent>> agents;
  int codebook = 0;  ///< precoding codebook size of coupled runs (0: movement actions only)
  TokenVersion observation = TokenVersion::kV1;  ///< the token layout the actors read
  Team(const SacConfig& sc, int uavs, int codebook_size = 0,
       TokenVersion layout = TokenVersion::kV1)
      : codebook(codebook_size), observation(layout) {
    const SacConfig net = with_layout(sc, layout);
    for (int k = 0; k < uavs; ++k) agents.push_back(std::make_unique<SacAgent>(net));
  }
  /// Every agent's action for the swarm at `positions` after `previous_moves` (empty: none yet),
  /// greedy or sampled, each among its safe actions as /v1/plan chooses (choose_safely); `tok`
  /// is scratch.
  std::vector<int> act(const Scenario& sc, const std::vector<Vec2>& positions, bool greedy,
                       torch::Generator& gen, TokenMatrix& tok,
                       const std::vector<int>& previous_moves = {}) {
    const SwarmState s = swarm_state(sc, positions, previous_moves);
    const TokenLayout layout = TokenLayout::of(observation, sc.params);
    return choose_safely(
        sc, positions, previous_moves,
        [&](std::size_t k, const std::vector<Vec2>&, const std::vector<int>&,
            const std::vector<char>& mask) {
          encode_observation(s, static_cast<int>(k), tok, layout);
          return agents[k]->act(tok, greedy, gen, &mask);
        },
        std::max(codebook, 1));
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
    ar.write("observation", torch::tensor(static_cast<std::int64_t>(observation)));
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
    if (checkpoint_observation(ar) != observation)
      throw std::runtime_error(path.string() + ": its actors read " +
                               std::string(TokenLayout{checkpoint_observation(ar)}.name()) +
                               ", this run's " + std::string(TokenLayout{observation}.name()));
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

/// The planner a TeacherSpec names, as a function of the swarm's positions.
inline Teacher make_teacher(const TeacherSpec& t, const Scenario& sc) {
  if (t.planner == "sca") {
    auto planner = std::make_shared<const ScaPlanner>(sc, t.sca);
    return [planner](const std::vector<Vec2>& p) { return planner->act(p); };
  }
  if (t.planner != "heuristic")
    throw std::invalid_argument("teacher '" + t.planner + "' is not a planner (sca, heuristic)");
  auto expert = std::make_shared<const HeuristicExpert>(sc);
  return [expert](const std::vector<Vec2>& p) { return expert->act(p); };
}

inline std::vector<fs::path> dataset_files(const fs::path& out) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("dataset", 0) == 0 && e.path().extension() == ".jsonl") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

inline Transition to_transition(int episode, std::uint64_t seed, const std::vector<Vec2>& before,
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

inline void set_threads(const TrainConfig& c) {
  // OpenBLAS (LibTorch's BLAS on Debian) starts its own thread pool at load time; with
  // LibTorch's threads on top, 2 cores are oversubscribed (measured: a distillation update
  // 25 % slower). Its pool follows the configured thread count when the library is present.
  set_blas_threads(c.threads);
  torch::set_num_threads(c.threads);
  torch::manual_seed(c.seed);
}

// Sets each UAV's codebook entry and returns the movement actions of joint actions.
inline std::vector<int> split_coupled(const std::vector<int>& joint, CodebookPrecoder& codebook) {
  std::vector<int> moves, entries;
  for (const int j : joint) {
    moves.push_back(j / kCodebookSize);
    entries.push_back(j % kCodebookSize);
  }
  codebook.set_choices(entries);
  return moves;
}

inline bool is_coupled(const std::string& run) {
  return run == "isac-coupled" || run == "masac-coupled";
}

// Coupled runs act over movement x codebook: joint = movement * kCodebookSize + entry.
inline SacConfig coupled_sac(const TrainConfig& c, const Scenario& sc) {
  SacConfig s = c.sac;
  s.actor.actions = ActionSpace(sc.params).size() * kCodebookSize;
  s.critic.actions = s.actor.actions;
  return s;
}

}  // namespace hetuav::train::detail

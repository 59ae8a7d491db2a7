// hetuav-bench-plan: swarm policy inference time (Eigen engine, float32) for paper-4uav and the
// N_K = 10 scale scenario, beside the paper's 15-16 ms per decision.
//
// The actors have random weights of the paper's architecture (d 64, 3 layers, 4 heads, ff 256,
// MLP 256-256-128, 25 actions): inference time does not depend on the values. One swarm
// decision = every UAV encodes its tokens and runs its own actor. --layout v2: the actors read
// hetuav-tokens-v2 (15 features, the GT claims computed per UAV) after one move of every UAV.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "hetuav/model/random.hpp"
#include "hetuav/model/scenario.hpp"
#include "hetuav/policy/actions.hpp"
#include "hetuav/policy/actor.hpp"
#include "hetuav/runtime/worker_pool.hpp"
#ifdef HETUAV_BENCH_TORCH
#include "hetuav/train/nets.hpp"
#endif

namespace {
using namespace hetuav;

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hetuav-bench-plan: swarm inference time against the paper's 15-16 ms"};
  int reps = 500;
  int threads = 2;
  app.add_option("--reps", reps, "Swarm decisions timed per scenario")->capture_default_str();
  app.add_option("--threads", threads, "Threads of the parallel run (the service's default)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  std::string layout_name = "v1";
  app.add_option("--layout", layout_name, "Token layout of the actors: v1 | v2")
      ->check(CLI::IsMember({"v1", "v2"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
#ifdef HETUAV_BENCH_TORCH
  torch::set_num_threads(threads);
#endif
  std::printf(
      "| scenario | UAVs | tokens per UAV | paper (ms) | 1 thread median (ms) | 1 thread p90 "
      "(ms) | %d threads median (ms) | %d threads p90 (ms) | paper / ours | LibTorch per UAV "
      "median (ms) | LibTorch batched median (ms) | LibTorch best / ours |\n",
      threads, threads);
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  WorkerPool pool(threads);
  for (const char* name : {"paper-4uav", "scale-10"}) {
    const Scenario sc = make_builtin_scenario(name, 30);
    std::vector<Vec2> start;
    for (const auto& u : sc.uavs) start.push_back(u.position);
    const TokenLayout layout =
        TokenLayout::of(layout_name == "v2" ? TokenVersion::kV2 : TokenVersion::kV1, sc.params);
    // After one move of every UAV (v2 reads it; v1 ignores it).
    const SwarmState s =
        swarm_state(sc, start, std::vector<int>(sc.uavs.size(), 2 * kDirections + 3));
    ActorConfig config;
    config.features = layout.features();
    std::vector<std::shared_ptr<const ActorWeights>> weights;
    for (std::size_t k = 0; k < sc.uavs.size(); ++k) weights.push_back(random_actor(config, k + 1));
    std::vector<VecF> probs;
    float sink = 0.0f;
    // One swarm decision = swarm_probabilities (encode + actor + softmax for every UAV), as
    // /v1/plan runs it; serially and spread over a pool of `threads`.
    auto time_swarm = [&](WorkerPool* pool) {
      std::vector<double> ms;
      for (int r = 0; r < reps + 20; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        swarm_probabilities(s, weights, probs, layout, pool);
        sink += probs[0][0];
        const double t =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        if (r >= 20) ms.push_back(t);  // after warm-up
      }
      std::sort(ms.begin(), ms.end());
      return std::make_pair(ms[ms.size() / 2], ms[(ms.size() * 9) / 10]);
    };
    const auto [med1, p90_1] = time_swarm(nullptr);
    const auto [med, p90] = time_swarm(&pool);
    const double paper = std::string(name) == "paper-4uav" ? 15.27 : 16.12;
    std::string torch_cols = " n/a (built without LibTorch) | n/a | n/a |";
#ifdef HETUAV_BENCH_TORCH
    {
      // The same weights in LibTorch: (a) one forward per UAV, as the engine does; (b) one
      // batched forward over all UAVs (every UAV sees the same entity count here).
      c10::InferenceMode guard;
      std::vector<train::TokenNet> tnets;
      for (const auto& w : weights) {
        tnets.emplace_back(w->config);
        train::load_actor_weights(tnets.back(), *w);
        tnets.back()->eval();
      }
      std::vector<torch::Tensor> toks;
      TokenMatrix tok;
      for (std::size_t k = 0; k < weights.size(); ++k) {
        encode_observation(s, static_cast<int>(k), tok, layout);
        toks.push_back(train::tokens_tensor(tok));
      }
      const auto batch = torch::cat(toks, 0);
      auto time_it = [&](auto&& f) {
        std::vector<double> t;
        for (int r = 0; r < reps / 2 + 10; ++r) {
          const auto t0 = std::chrono::steady_clock::now();
          f();
          const double x =
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                  .count();
          if (r >= 10) t.push_back(x);
        }
        std::sort(t.begin(), t.end());
        return t[t.size() / 2];
      };
      const double per_uav = time_it([&] {
        for (std::size_t k = 0; k < tnets.size(); ++k)
          sink += tnets[k]->forward(toks[k])[0][0].item<float>();
      });
      const double batched = time_it([&] {
        // One network for the whole batch: a lower bound on LibTorch's cost (per-UAV weights
        // would need a forward per actor anyway).
        sink += tnets[0]->forward(batch)[0][0].item<float>();
      });
      char buf[160];
      std::snprintf(buf, sizeof buf, " %.3f | %.3f | %.1fx |", per_uav, batched,
                    std::min(per_uav, batched) / med);
      torch_cols = buf;
    }
#endif
    std::printf("| %s | %zu | %d | %.2f | %.3f | %.3f | %.3f | %.3f | %.1fx |%s%s\n", name,
                sc.uavs.size(), s.tokens(), paper, med1, p90_1, med, p90, paper / med,
                torch_cols.c_str(), sink == 12345.f ? " " : "");
  }
  return 0;
}

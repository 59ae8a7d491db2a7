// hetuav-bench-plan: swarm policy inference time (Eigen engine, float32) for paper-4uav and the
// N_K = 10 scale scenario, beside the paper's 15-16 ms per decision.
//
// The actors have random weights of the paper's architecture (d 64, 3 layers, 4 heads, ff 256,
// MLP 256-256-128, 25 actions): inference time does not depend on the values. One swarm
// decision = every UAV encodes its tokens and runs its own actor.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>

#include "hetuav/actor.hpp"
#include "hetuav/random.hpp"
#include "hetuav/scenario.hpp"

namespace {
using namespace hetuav;

std::shared_ptr<const ActorWeights> random_actor(std::uint64_t seed) {
  ActorWeights w;
  allocate_actor(w);
  Rng rng(seed);
  for (const auto& spec : actor_tensor_specs(w.config)) {
    float* p = actor_tensor_data(w, spec.name);
    std::size_t n = 1;
    for (int d : spec.shape) n *= static_cast<std::size_t>(d);
    const double fan = spec.shape.size() == 2 ? spec.shape[1] : 1.0;
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<float>(rng.normal() / std::sqrt(fan));
  }
  return std::make_shared<const ActorWeights>(std::move(w));
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hetuav-bench-plan: swarm inference time against the paper's 15-16 ms"};
  int reps = 500;
  app.add_option("--reps", reps, "Swarm decisions timed per scenario")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::printf(
      "| scenario | UAVs | tokens per UAV | paper (ms) | median (ms) | p90 (ms) | paper / ours "
      "|\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const char* name : {"paper-4uav", "scale-10"}) {
    const Scenario sc = make_builtin_scenario(name, 30);
    SwarmState s;
    s.area_m = sc.params.area_m;
    for (const auto& u : sc.uavs) {
      s.uav_positions.push_back(u.position);
      s.coverage_m.push_back(u.coverage_m);
      s.capacity.push_back(u.capacity);
    }
    for (const auto& g : sc.gts) s.gts.push_back(g.position);
    for (const auto& e : sc.eves) s.eves.push_back(e.position);
    std::vector<ActorNetwork> nets;
    for (std::size_t k = 0; k < sc.uavs.size(); ++k) nets.emplace_back(random_actor(k + 1));
    TokenMatrix tok;
    VecF logits;
    float sink = 0.0f;
    std::vector<double> ms;
    for (int r = 0; r < reps + 20; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t k = 0; k < nets.size(); ++k) {
        encode_observation(s, static_cast<int>(k), tok);
        nets[k].logits(tok, logits);
        sink += logits[0];
      }
      const double t =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (r >= 20) ms.push_back(t);  // after warm-up
    }
    std::sort(ms.begin(), ms.end());
    const double med = ms[ms.size() / 2], p90 = ms[(ms.size() * 9) / 10];
    const double paper = std::string(name) == "paper-4uav" ? 15.27 : 16.12;
    std::printf("| %s | %zu | %d | %.2f | %.3f | %.3f | %.1fx |%s\n", name, sc.uavs.size(),
                s.tokens(), paper, med, p90, paper / med, sink == 12345.f ? " " : "");
  }
  std::printf(
      "\nLibTorch's forward pass of the same weights is not measured yet (libtorch-dev is "
      "not installed by scripts/setup; it comes with the trainer issue).\n");
  return 0;
}

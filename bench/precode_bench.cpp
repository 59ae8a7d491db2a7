// hetuav-bench precode: per-slot precoding time and objective on the paper's scale scenarios,
// printed beside the paper's MOSEK figures (../shared/spec/TARGETS.md).
//
//   hetuav-bench [--slots N] [--seed S] [--scenarios scale-2,scale-4,...] [--methods s2dc,direct]
//                [--motion random|expert]
//
// Problems come from the environment: the scenario's UAVs fly seeded random moves (--motion
// random, the default) or the heuristic expert's trajectory (--motion expert: the UAVs reach
// their targets and serve up to their capacity, so the problems are larger), and each slot's
// channels and greedy association define one precoding problem. Every method solves the same
// problems; times are medians over slots, objectives are means.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <sstream>

#include "hetuav/baselines.hpp"
#include "hetuav/environment.hpp"
#include "hetuav/expert.hpp"
#include "hetuav/simple_policies.hpp"

namespace {

using namespace hetuav;

// Paper, runtime table: S2DC per slot with MOSEK on 32 threads (ms).
const std::map<std::string, double> kPaperS2dcMs = {{"scale-2", 425.34},
                                                    {"scale-4", 1135.77},
                                                    {"scale-6", 2581.45},
                                                    {"scale-8", 4071.89},
                                                    {"scale-10", 5916.36}};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hetuav-bench: precoding runtime and objective against the paper's table"};
  int slots = 3;
  std::uint64_t seed = 30;
  std::string scenarios = "scale-2,scale-4,scale-6,scale-8,scale-10";
  std::string methods = "s2dc,direct,zf,mrt";
  app.add_option("--slots", slots, "Slots (problems) per scenario")->capture_default_str();
  app.add_option("--seed", seed, "Layout, channel and motion seed")->capture_default_str();
  app.add_option("--scenarios", scenarios, "Comma-separated scenario names")->capture_default_str();
  app.add_option("--methods", methods, "Comma-separated methods")->capture_default_str();
  std::string motion = "random";
  app.add_option("--motion", motion, "How the UAVs fly between slots: random or expert")
      ->check(CLI::IsMember({"random", "expert"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const auto method_list = split(methods);
  std::printf(
      "# precode benchmark: %d slot(s) per scenario, seed %llu, %s motion, median ms per slot\n",
      slots, static_cast<unsigned long long>(seed), motion.c_str());
  std::printf("| scenario | served GTs | paper S2DC ms | target ms (1/20) |");
  for (const auto& m : method_list)
    std::printf(" %s ms median / p90 / iters | %s mean F |", m.c_str(), m.c_str());
  std::printf(" s2dc / paper |\n|---|---|---|---|");
  for (std::size_t i = 0; i < method_list.size(); ++i) std::printf("---|---|");
  std::printf("---|\n");
  for (const auto& name : split(scenarios)) {
    const Scenario sc = make_builtin_scenario(name, seed);
    Environment env(sc, std::make_shared<MrtPrecoder>());
    env.reset(seed);
    std::vector<PrecodingProblem> problems;
    std::vector<double> served;
    const HeuristicExpert expert(sc);
    for (int t = 0; t < slots && !env.done(); ++t) {
      const auto r =
          env.step(motion == "expert" ? expert.act(env.state().uav_positions)
                                      : random_actions(env.action_space(),
                                                       static_cast<int>(sc.uavs.size()), seed, t));
      problems.push_back(env.problem_at(r.positions, r.slot));
      served.push_back(problems.back().served_count());
    }
    std::printf("| %s | %.0f |", name.c_str(), median(served));
    const auto paper = kPaperS2dcMs.find(name);
    if (paper != kPaperS2dcMs.end()) {
      std::printf(" %.1f | %.1f |", paper->second, paper->second / 20.0);
    } else {
      std::printf(" - | - |");
    }
    double s2dc_ms = 0.0;
    for (const auto& m : method_list) {
      std::vector<double> ms;
      double fsum = 0.0, isum = 0.0;
      for (const auto& p : problems) {
        auto pre = make_precoder(m, {});
        const auto t0 = std::chrono::steady_clock::now();
        const auto rep = pre->precode(p, nullptr);
        ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
        fsum += rep.evaluation.objective;
        isum += rep.iterations;
      }
      const double med = median(ms);
      if (m == "s2dc") s2dc_ms = med;
      std::sort(ms.begin(), ms.end());
      const double p90 = ms.empty() ? 0.0 : ms[std::min(ms.size() - 1, (ms.size() * 9) / 10)];
      const double n = problems.empty() ? 1.0 : static_cast<double>(problems.size());
      std::printf(" %.1f / %.1f / %.1f | %.3f |", med, p90, isum / n, fsum / n);
      std::fflush(stdout);
    }
    if (paper != kPaperS2dcMs.end() && s2dc_ms > 0.0) {
      std::printf(" %.3f |\n", s2dc_ms / paper->second);
    } else {
      std::printf(" - |\n");
    }
  }
  return 0;
}

// hetuav-bench precode: per-slot precoding time and objective on the paper's scale scenarios,
// printed beside the paper's MOSEK figures (docs/targets.md).
//
//   hetuav-bench [--slots N] [--seed S] [--scenarios scale-2,scale-4,...] [--methods s2dc,direct]
//                [--motion random|expert] [--warm]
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
#include <tuple>

#include "hetuav/planning/environment.hpp"
#include "hetuav/planning/expert.hpp"
#include "hetuav/planning/simple_policies.hpp"
#include "hetuav/precoding/baselines.hpp"
#include "hetuav/precoding/s2dc.hpp"
#include "hetuav/testing/population.hpp"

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

// KEY=VALUE,... over S2dcOptions' defaults; throws naming a bad key or value.
S2dcOptions parse_s2dc_overrides(const std::string& text) {
  S2dcOptions o;
  for (const auto& kv : split(text)) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("'" + kv + "' is not KEY=VALUE");
    const std::string key = kv.substr(0, eq), text_value = kv.substr(eq + 1);
    double v = 0.0;
    std::size_t used = 0;
    try {
      v = std::stod(text_value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text_value.size())
      throw std::invalid_argument("'" + key + "' needs a number, got '" + text_value + "'");
    const auto as_int = [&]() { return static_cast<int>(v); };
    if (key == "max_iterations")
      o.max_iterations = as_int();
    else if (key == "probe_iterations")
      o.probe_iterations = as_int();
    else if (key == "finalists")
      o.finalists = as_int();
    else if (key == "threads")
      o.threads = as_int();
    else if (key == "ipopt_max_iterations")
      o.ipopt_max_iterations = as_int();
    else if (key == "ipopt_tolerance")
      o.ipopt_tolerance = v;
    else if (key == "ipopt_relative_tolerance")
      o.ipopt_relative_tolerance = v;
    else if (key == "polish")
      o.polish = v != 0.0;
    else if (key == "polish_max_iterations")
      o.polish_max_iterations = as_int();
    else if (key == "polish_warm_start")
      o.polish_warm_start = v != 0.0;
    else if (key == "polish_mu_init")
      o.polish_mu_init = v;
    else if (key == "ipopt_warm_duals")
      o.ipopt_warm_duals = v != 0.0;
    else if (key == "ipopt_warm_mu_init")
      o.ipopt_warm_mu_init = v;
    else if (key == "ipopt_mu_init")
      o.ipopt_mu_init = v;
    else if (key == "trial_max_iterations")
      o.trial_max_iterations = static_cast<int>(v);
    else if (key == "total_covariance_blocks")
      o.total_covariance_blocks = v != 0.0;
    else if (key == "convex_hessian")
      o.convex_hessian = v != 0.0;
    else if (key == "psd_form")  // 0: kFactor, 1: kCholesky, 2: kAuto (the default)
      o.psd_form = v == 0.0   ? hetuav::S2dcPsdForm::kFactor
                   : v == 1.0 ? hetuav::S2dcPsdForm::kCholesky
                              : hetuav::S2dcPsdForm::kAuto;
    else if (key == "extrapolate")
      o.extrapolate = v != 0.0;
    else if (key == "penalty_initial")
      o.penalty_initial = v;
    else if (key == "penalty_growth")
      o.penalty_growth = v;
    else if (key == "penalty_max")
      o.penalty_max = v;
    else if (key == "relaxed_phase")
      o.relaxed_phase = v != 0.0;
    else if (key == "common_finalist")
      o.common_finalist = v != 0.0;
    else if (key == "polish_candidates")
      o.polish_candidates = as_int();
    else if (key == "cold_retry_iterations")
      o.cold_retry_iterations = as_int();
    else if (key == "tolerance")
      o.tolerance = v;
    else if (key == "revive_common_fraction")
      o.revive_common_fraction = v;
    else if (key == "flat_fallback")
      o.flat_fallback = v != 0.0;
    else if (key == "flat_fallback_iterations")
      o.flat_fallback_iterations = static_cast<int>(v);
    else
      throw std::invalid_argument("unknown option '" + key + "'");
  }
  o.validate();
  return o;
}

// Two lines per start (totals; each DC step's Ipopt iterations and outcome) and one for the
// polish: where an S2DC solve spends its time.
void print_trace(std::FILE* out, const std::string& scenario, const PrecodingProblem& p,
                 const PrecodeReport& rep, const S2dcDiagnostics& d) {
  std::fprintf(out, "%s: K=%d served=%d eves=%d: F %.4f in %.1f ms (%s)\n", scenario.c_str(),
               p.uavs(), p.served_count(), p.eves(), rep.evaluation.objective, rep.solve_ms,
               rep.message.c_str());
  for (const auto& s : d.starts) {
    std::fprintf(out, "  start %-10s %2zu DC steps %4d Ipopt its %8.1f ms  F %.4f  [%s]%s\n",
                 s.start.c_str(), s.step_ipopt_iterations.size(), s.ipopt_iterations, s.ms,
                 s.final_objective, s.stop_reason.c_str(),
                 s.start == d.chosen_start ? " (chosen)" : "");
    // Each DC step's Ipopt iterations and outcome.
    std::fprintf(out, "   ");
    for (std::size_t l = 0; l < s.step_ipopt_iterations.size(); ++l)
      std::fprintf(out, " %d:%s", s.step_ipopt_iterations[l], s.step_status[l].c_str());
    std::fprintf(out, "\n");
  }
  std::fprintf(out, "  polish     %4d Ipopt its %8.1f ms  %s\n", d.polish_ipopt_iterations,
               d.polish_ms, d.polish_improved ? "improved" : "no gain");
  if (d.fallback_ipopt_iterations > 0)
    std::fprintf(out, "  flat-region fallback %d Ipopt its\n", d.fallback_ipopt_iterations);
}

// S2DC vs the direct NLP and MRT on the random population: how often S2DC is at least as good,
// mean and worst F ratios, median times.
int run_population(int count, int first, const S2dcOptions& options, bool trace) {
  std::printf(
      "| instance | K | M | served | eves | s2dc F | direct F | mrt F | s2dc ms | direct ms |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  const PopulationSummary s = compare_on_population(
      count, options,
      [&](const PopulationInstance& in) {
        const PrecodingProblem& p = *in.problem;
        if (trace) {
          print_trace(stderr, "instance " + std::to_string(in.index), p, in.s2dc, in.diagnostics);
          std::fprintf(stderr, "  direct: F %.4f (%s)\n", in.direct.evaluation.objective,
                       in.direct.message.c_str());
        }
        std::printf("| %d | %d | %d | %d | %d | %.4f | %.4f | %.4f | %.1f | %.1f |\n", in.index,
                    p.uavs(), p.antennas, p.served_count(), p.eves(), in.s2dc.evaluation.objective,
                    in.direct.evaluation.objective, in.mrt.evaluation.objective, in.s2dc.solve_ms,
                    in.direct.solve_ms);
        std::fflush(stdout);
      },
      first);
  std::printf(
      "\npopulation of %d: S2DC >= MRT on %d, >= direct on %d; F ratio to direct mean %.3f, "
      "worst %.3f; median ms S2DC %.1f, direct %.1f\n",
      s.count, s.s2dc_ge_mrt, s.s2dc_ge_direct, s.mean_ratio_direct, s.worst_ratio_direct,
      s.median_ms_s2dc, s.median_ms_direct);
  return 0;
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
  std::string s2dc_overrides;
  app.add_option(
      "--s2dc", s2dc_overrides,
      "S2DC option overrides, KEY=VALUE,... (max_iterations, probe_iterations, finalists, "
      "threads, ipopt_max_iterations, ipopt_tolerance, ipopt_relative_tolerance, ipopt_mu_init, "
      "ipopt_warm_duals, ipopt_warm_mu_init, psd_form, total_covariance_blocks, convex_hessian, "
      "trial_max_iterations, polish, "
      "polish_max_iterations, "
      "polish_warm_start, polish_mu_init, extrapolate, penalty_initial, penalty_growth, "
      "penalty_max, relaxed_phase, "
      "tolerance, cold_retry_iterations, polish_candidates, common_finalist, "
      "revive_common_fraction, flat_fallback, flat_fallback_iterations)");
  std::string s2dc_b_overrides;
  app.add_option("--s2dc-b", s2dc_b_overrides,
                 "Option overrides (as --s2dc) of a second S2DC, the method s2dc_b: an A/B "
                 "comparison. Methods run slot by slot in turn (the machine's speed drift hits "
                 "both alike) and the table is followed by the median per-slot time ratio "
                 "s2dc_b / s2dc");
  int population = 0;
  app.add_option("--population", population,
                 "Instead of the scenario table: S2DC against the direct NLP and the matched "
                 "filter on N random problems of the population (testing/: seeds 7000...)");
  int population_first = 0;
  app.add_option("--population-first", population_first,
                 "First instance of --population (seed 7000 + it)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  bool warm = false;
  app.add_flag("--warm", warm,
               "Solve each scenario's slots in order, each warm-started from the same method's "
               "answer of the previous slot carried over to the new association (as the "
               "environment and the harness do); default: every slot cold");
  bool trace = false;
  app.add_flag("--trace", trace,
               "Per problem, print S2DC's stages to stderr (per start: DC steps, Ipopt "
               "iterations, ms; the polish)");
  CLI11_PARSE(app, argc, argv);

  const auto method_list = split(methods);
  S2dcOptions s2dc_options, s2dc_b_options;
  for (auto [flag, text, options] : {std::tuple{"--s2dc", &s2dc_overrides, &s2dc_options},
                                     std::tuple{"--s2dc-b", &s2dc_b_overrides, &s2dc_b_options}}) {
    try {
      *options = parse_s2dc_overrides(*text);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "hetuav-bench: %s: %s\n", flag, e.what());
      return 2;
    }
  }
  std::vector<std::string> ab_lines;
  if (population > 0) return run_population(population, population_first, s2dc_options, trace);
  std::printf(
      "# precode benchmark: %d slot(s) per scenario, seed %llu, %s motion, %s, median ms per "
      "slot\n",
      slots, static_cast<unsigned long long>(seed), motion.c_str(),
      warm ? "warm-started from the previous slot" : "cold starts");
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
    // Slot by slot, every method in turn (each keeps its own previous answer for --warm): a
    // drift of the machine's speed hits every method alike.
    struct MethodRun {
      std::vector<double> ms;
      double fsum = 0.0, isum = 0.0;
      Precoders previous;
    };
    std::vector<MethodRun> runs(method_list.size());
    for (std::size_t t = 0; t < problems.size(); ++t) {
      const PrecodingProblem& p = problems[t];
      for (std::size_t k = 0; k < method_list.size(); ++k) {
        // Odd slots run the methods in reverse order (no method always runs first).
        const std::size_t mi = t % 2 == 0 ? k : method_list.size() - 1 - k;
        const std::string& m = method_list[mi];
        MethodRun& run = runs[mi];
        Precoders w;
        const Precoders* ws = nullptr;
        if (warm && t > 0) {
          w = carry_over(p, problems[t - 1].served, run.previous);
          ws = &w;
        }
        std::unique_ptr<Precoder> pre;
        if (m == "s2dc") {
          pre = std::make_unique<S2dcPrecoder>(s2dc_options);
        } else if (m == "s2dc_b") {
          pre = std::make_unique<S2dcPrecoder>(s2dc_b_options);
        } else {
          pre = make_precoder(m, {});
        }
        S2dcDiagnostics diag;
        auto* s2dc = trace ? dynamic_cast<S2dcPrecoder*>(pre.get()) : nullptr;
        const auto t0 = std::chrono::steady_clock::now();
        const auto rep = s2dc ? s2dc->precode(p, ws, &diag) : pre->precode(p, ws);
        if (s2dc) print_trace(stderr, name + (m == "s2dc_b" ? " (s2dc_b)" : ""), p, rep, diag);
        run.ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
        run.fsum += rep.evaluation.objective;
        run.isum += rep.iterations;
        run.previous = rep.precoders;
      }
    }
    double s2dc_ms = 0.0;
    const double n = problems.empty() ? 1.0 : static_cast<double>(problems.size());
    for (std::size_t mi = 0; mi < method_list.size(); ++mi) {
      std::vector<double> ms = runs[mi].ms;
      const double med = median(ms);
      if (method_list[mi] == "s2dc") s2dc_ms = med;
      std::sort(ms.begin(), ms.end());
      const double p90 = ms.empty() ? 0.0 : ms[std::min(ms.size() - 1, (ms.size() * 9) / 10)];
      std::printf(" %.1f / %.1f / %.1f | %.3f |", med, p90, runs[mi].isum / n, runs[mi].fsum / n);
    }
    const auto a = std::find(method_list.begin(), method_list.end(), "s2dc");
    const auto b = std::find(method_list.begin(), method_list.end(), "s2dc_b");
    if (a != method_list.end() && b != method_list.end()) {
      const MethodRun& ra = runs[static_cast<std::size_t>(a - method_list.begin())];
      const MethodRun& rb = runs[static_cast<std::size_t>(b - method_list.begin())];
      std::vector<double> ratio;
      for (std::size_t t = 0; t < ra.ms.size(); ++t) ratio.push_back(rb.ms[t] / ra.ms[t]);
      ab_lines.push_back(name + ": s2dc_b / s2dc per-slot time, median " +
                         std::to_string(median(ratio)) + " over " + std::to_string(ratio.size()) +
                         " slots; mean F " + std::to_string(ra.fsum / n) + " vs " +
                         std::to_string(rb.fsum / n));
    }
    if (paper != kPaperS2dcMs.end() && s2dc_ms > 0.0) {
      std::printf(" %.3f |\n", s2dc_ms / paper->second);
    } else {
      std::printf(" - |\n");
    }
  }
  for (const auto& line : ab_lines) std::printf("%s\n", line.c_str());
  return 0;
}

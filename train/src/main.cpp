// hetuav-train: the trainer's stages (DAgger: teachers, dagger, agreement; LLM-HeMARL: collect,
// distill, adapt; both: export, eval). See train/README.md for the recipes.
#include <CLI/CLI.hpp>
#include <fstream>
#include <functional>
#include <iostream>

#include "hetuav/train/pipeline.hpp"

namespace {

using hetuav::train::TrainConfig;
using Stage = std::function<void(const TrainConfig&)>;

// Each subcommand shares --config, --preset and --out and names the stage it runs; the chosen
// stage runs once the configuration is resolved.
struct Cli {
  CLI::App app{
      "hetuav-train: planner teachers and DAgger, expert data, CQL distillation, online "
      "ISAC, policy export"};
  std::string config_file, preset, out;
  Stage chosen;

  CLI::App* stage(const std::string& name, const std::string& help, Stage run) {
    auto* sub = app.add_subcommand(name, help);
    sub->add_option("--config", config_file, "JSON configuration (fields over the preset)");
    sub->add_option("--preset", preset, "paper | budget (default: the file's, else budget)");
    sub->add_option("--out", out, "output directory (overrides the configuration's)");
    sub->callback([this, run = std::move(run)] { chosen = run; });
    return sub;
  }

  TrainConfig config() const {
    nlohmann::json file = nlohmann::json::object();
    if (!config_file.empty()) {
      std::ifstream in(config_file);
      if (!in) throw std::runtime_error("cannot read " + config_file);
      file = nlohmann::json::parse(in);
    }
    if (!out.empty()) file["out"] = out;
    return hetuav::train::load_config(file, preset);
  }
};

}  // namespace

int main(int argc, char** argv) {
  using namespace hetuav::train;
  Cli cli;
  cli.app.require_subcommand(1);
  std::ostream& log = std::cout;
  int shard = 0, shards = 1;
  auto* c_collect = cli.stage("collect", "expert episodes -> dataset.jsonl",
                              [&](const TrainConfig& c) { collect(c, log, shard, shards); });
  c_collect->add_option("--shard", shard, "this process's shard (0-based)");
  c_collect->add_option("--shards", shards, "number of shards (run them in parallel)");
  cli.stage("distill", "CQL distillation -> distilled.pt",
            [&](const TrainConfig& c) { distill(c, log); });
  cli.stage("teachers", "the candidate teachers' own episodes -> teachers/summary.{md,json}",
            [&](const TrainConfig& c) { measure_teachers(c, log); });
  cli.stage("dagger", "DAgger from a planner teacher -> dagger/checkpoint.pt",
            [&](const TrainConfig& c) { dagger(c, log); });
  std::string study_data;
  int study_uav = 0, study_holdout = 0, study_epochs = 20;
  std::vector<std::string> study_sizes;
  auto* c_study = cli.stage(
      "agreement", "held-out teacher agreement per feature set and network size -> agreement/",
      [&](const TrainConfig& c) {
        agreement_study(c, study_data, study_uav, study_holdout, study_epochs, study_sizes, log);
      });
  c_study->add_option("--data", study_data, "a DAgger data file (OUT/dagger/data.pt)")->required();
  c_study->add_option("--uav", study_uav, "whose labelled states");
  c_study->add_option("--holdout-from", study_holdout, "first held-out state (earlier: training)")
      ->required();
  c_study->add_option("--epochs", study_epochs, "passes over the training states");
  c_study->add_option("--sizes", study_sizes, "small, paper, wide (default: all)")
      ->delimiter(',')
      ->check(CLI::IsMember({"small", "paper", "wide"}));
  std::string run = "guided";
  cli.stage("adapt", "online ISAC -> RUN/checkpoint.pt",
            [&](const TrainConfig& c) { adapt(c, run, log); })
      ->add_option("--run", run,
                   "guided (from distilled.pt) | finetune (from the DAgger student, "
                   "dagger/best.pt) | scratch (ISAC-S2DC) | masac (MASAC-S2DC: "
                   "one replay buffer shared by all UAVs) | isac-coupled | masac-coupled "
                   "(ISAC / MASAC picking precoding from the codebook, no S2DC)")
      ->check(CLI::IsMember(
          {"guided", "finetune", "scratch", "masac", "isac-coupled", "masac-coupled"}));
  std::string checkpoint, name;
  auto* c_export = cli.stage(
      "export", "a checkpoint -> policies/NAME.{json,safetensors}", [&](const TrainConfig& c) {
        const auto ck = checkpoint.empty()
                            ? (std::filesystem::path(c.out) / "guided" / "checkpoint.pt").string()
                            : checkpoint;
        export_policy(c, ck, name.empty() ? c.policy_name : name, log);
      });
  c_export->add_option("--checkpoint", checkpoint, "default: OUT/guided/checkpoint.pt");
  c_export->add_option("--name", name, "policy name (default: the configuration's)");
  std::vector<std::uint64_t> seeds = {30, 40, 50, 60};
  std::vector<std::string> policies;
  bool merge_only = false;
  auto* c_eval = cli.stage("eval", "policies vs expert, SCA, hover, random -> eval/",
                           [&](const TrainConfig& c) {
                             if (merge_only)
                               merge_eval(c, policies, log);
                             else
                               evaluate(c, seeds, policies, log);
                           });
  c_eval->add_option("--seeds", seeds, "channel seeds")->delimiter(',');
  c_eval->add_option("--policies", policies, "exported policy names")->delimiter(',')->required();
  c_eval->add_flag("--merge-only", merge_only, "only merge the outputs of an earlier eval");
  std::string coupled_run = "isac-coupled";
  auto* c_evc =
      cli.stage("eval-coupled", "greedy episodes of a coupled run -> eval/RUN/summary.json",
                [&](const TrainConfig& c) { eval_coupled(c, coupled_run, seeds, log); });
  c_evc->add_option("--run", coupled_run, "isac-coupled | masac-coupled")
      ->check(CLI::IsMember({"isac-coupled", "masac-coupled"}));
  c_evc->add_option("--seeds", seeds, "channel seeds")->delimiter(',');
  cli.stage("config", "print the resolved configuration",
            [&](const TrainConfig& c) { std::cout << to_json(c).dump(2) << "\n"; });
  CLI11_PARSE(cli.app, argc, argv);
  std::cout << std::unitbuf;  // progress reaches log files as it happens
  try {
    cli.chosen(cli.config());
  } catch (const std::exception& e) {
    std::cerr << "hetuav-train: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

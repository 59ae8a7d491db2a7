// hetuav-train: the LLM-HeMARL pipeline (collect, distill, adapt, export, eval). See
// train/README.md for the recipe that made the shipped policies.
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>

#include "hetuav/train/pipeline.hpp"

int main(int argc, char** argv) {
  using namespace hetuav::train;
  CLI::App app{"hetuav-train: expert data, CQL distillation, online ISAC, policy export"};
  app.require_subcommand(1);
  std::string config_file, preset, out;
  auto common = [&](CLI::App* sub) {
    sub->add_option("--config", config_file, "JSON configuration (fields over the preset)");
    sub->add_option("--preset", preset, "paper | budget (default: the file's, else budget)");
    sub->add_option("--out", out, "output directory (overrides the configuration's)");
  };
  auto* c_collect = app.add_subcommand("collect", "expert episodes -> dataset.jsonl");
  int shard = 0, shards = 1;
  common(c_collect);
  c_collect->add_option("--shard", shard, "this process's shard (0-based)");
  c_collect->add_option("--shards", shards, "number of shards (run them in parallel)");
  auto* c_distill = app.add_subcommand("distill", "CQL distillation -> distilled.pt");
  common(c_distill);
  auto* c_teachers = app.add_subcommand(
      "teachers", "the candidate teachers' own episodes -> teachers/summary.{md,json}");
  common(c_teachers);
  auto* c_dagger =
      app.add_subcommand("dagger", "DAgger from a planner teacher -> dagger/checkpoint.pt");
  common(c_dagger);
  auto* c_study = app.add_subcommand(
      "agreement", "held-out teacher agreement per feature set and network size -> agreement/");
  std::string study_data;
  int study_uav = 0, study_holdout = 0, study_epochs = 20;
  common(c_study);
  c_study->add_option("--data", study_data, "a DAgger data file (OUT/dagger/data.pt)")->required();
  c_study->add_option("--uav", study_uav, "whose labelled states");
  c_study->add_option("--holdout-from", study_holdout, "first held-out state (earlier: training)")
      ->required();
  c_study->add_option("--epochs", study_epochs, "passes over the training states");
  auto* c_adapt = app.add_subcommand("adapt", "online ISAC -> RUN/checkpoint.pt");
  std::string run = "guided";
  common(c_adapt);
  c_adapt
      ->add_option("--run", run,
                   "guided (from distilled.pt) | scratch (ISAC-S2DC) | masac (MASAC-S2DC: "
                   "one replay buffer shared by all UAVs) | isac-coupled | masac-coupled "
                   "(ISAC / MASAC picking precoding from the codebook, no S2DC)")
      ->check(CLI::IsMember({"guided", "scratch", "masac", "isac-coupled", "masac-coupled"}));
  auto* c_export = app.add_subcommand("export", "a checkpoint -> policies/NAME.{json,safetensors}");
  std::string checkpoint, name;
  common(c_export);
  c_export->add_option("--checkpoint", checkpoint, "default: OUT/guided/checkpoint.pt");
  c_export->add_option("--name", name, "policy name (default: the configuration's)");
  auto* c_eval = app.add_subcommand("eval", "policies vs expert, hover, random -> eval/");
  std::vector<std::uint64_t> seeds = {30, 40, 50, 60};
  std::vector<std::string> policies;
  common(c_eval);
  c_eval->add_option("--seeds", seeds, "channel seeds")->delimiter(',');
  c_eval->add_option("--policies", policies, "exported policy names")->delimiter(',')->required();
  bool merge_only = false;
  c_eval->add_flag("--merge-only", merge_only, "only merge the outputs of an earlier eval");
  auto* c_evc = app.add_subcommand("eval-coupled",
                                   "greedy episodes of a coupled run -> eval/RUN/summary.json");
  std::string coupled_run = "isac-coupled";
  common(c_evc);
  c_evc->add_option("--run", coupled_run, "isac-coupled | masac-coupled")
      ->check(CLI::IsMember({"isac-coupled", "masac-coupled"}));
  c_evc->add_option("--seeds", seeds, "channel seeds")->delimiter(',');
  auto* c_show = app.add_subcommand("config", "print the resolved configuration");
  common(c_show);
  CLI11_PARSE(app, argc, argv);
  std::cout << std::unitbuf;  // progress reaches log files as it happens
  try {
    nlohmann::json file = nlohmann::json::object();
    if (!config_file.empty()) {
      std::ifstream in(config_file);
      if (!in) throw std::runtime_error("cannot read " + config_file);
      file = nlohmann::json::parse(in);
    }
    if (!out.empty()) file["out"] = out;
    const TrainConfig cfg = load_config(file, preset);
    if (c_show->parsed()) {
      std::cout << to_json(cfg).dump(2) << "\n";
    } else if (c_collect->parsed()) {
      collect(cfg, std::cout, shard, shards);
    } else if (c_distill->parsed()) {
      distill(cfg, std::cout);
    } else if (c_teachers->parsed()) {
      measure_teachers(cfg, std::cout);
    } else if (c_study->parsed()) {
      agreement_study(cfg, study_data, study_uav, study_holdout, study_epochs, std::cout);
    } else if (c_dagger->parsed()) {
      dagger(cfg, std::cout);
    } else if (c_adapt->parsed()) {
      adapt(cfg, run, std::cout);
    } else if (c_export->parsed()) {
      const std::string ck =
          checkpoint.empty()
              ? (std::filesystem::path(cfg.out) / "guided" / "checkpoint.pt").string()
              : checkpoint;
      export_policy(cfg, ck, name.empty() ? cfg.policy_name : name, std::cout);
    } else if (c_evc->parsed()) {
      eval_coupled(cfg, coupled_run, seeds, std::cout);
    } else if (c_eval->parsed()) {
      if (merge_only)
        merge_eval(cfg, policies, std::cout);
      else
        evaluate(cfg, seeds, policies, std::cout);
    }
  } catch (const std::exception& e) {
    std::cerr << "hetuav-train: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

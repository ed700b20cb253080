// `wmfc train --config experiments/success.yaml`: trains the latent world model of one class
// (train.class) on the latents of the frozen tokenizer, into the run folder train.out, and ends
// with the predictor report of its validation pairs (training/predictors.h).
// `wmfc predictors --config experiments/success.yaml [--split val]`: the same report for the
// run's best.pt on the train, val or calib split.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/distributed.h"
#include "pipeline/detector.h"
#include "pipeline/experiment.h"
#include "pipeline/train.h"

namespace wmfc::cli {
namespace fs = std::filesystem;

namespace {

// Writes the report to `file` and prints it on stdout as a Markdown table.
void publish(const PredictorReport& report, const fs::path& file) {
  write_predictor_report(file, report);
  std::printf("\n%s\n", report.markdown().c_str());
  spdlog::info("predictor report → {}", file.string());
}

}  // namespace

void add_train_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static RunFolderFlags run_flags;
  CLI::App* train = registry.add(app, "train", "train the latent world model of one class", [] {
    const Experiment e = load_experiment(config_path, overrides);
    const FitResult fit = train_world_model(e, run_flags.mode(), run_flags.overwrite);
    if (!is_main_process()) return;  // a data-parallel job reports once, from rank 0
    std::printf("trained %s world model: %lld epochs, best val_loss %.6g → %s\n",
                to_string(e.train.video_class), static_cast<long long>(fit.epochs), fit.best_score,
                fit.best_path.string().c_str());
    publish(predictor_report(e, fit.best_path, Split::kVal, /*with_loss=*/true),
            e.train.out / "predictors.json");
  });
  add_experiment_options(train, config_path, overrides);
  add_run_folder_options(train, run_flags);
}

void add_predictors_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static std::string split_name = "val";
  static bool latent_only = false;
  CLI::App* command = registry.add(
      app, "predictors",
      "loss and latent error of the floor, persistence and the trained world model (train.out) "
      "on the pairs of both classes",
      [] {
        const Experiment e = load_experiment(config_path, overrides);
        const Split split = *parse_split(split_name);
        const std::string stem = latent_only ? "predictors_latent" : "predictors";
        const fs::path file =
            e.train.out /
            (split == Split::kVal ? stem + ".json" : stem + "_" + split_name + ".json");
        publish(predictor_report(e, best_checkpoint(e.train.out), split, !latent_only), file);
      });
  add_experiment_options(command, config_path, overrides);
  command
      ->add_option("--split", split_name,
                   "pairs of this split: train | val (as `wmfc train` splits them) | calib; "
                   "never test")
      ->check(CLI::IsMember({"train", "val", "calib"}))
      ->capture_default_str();
  command->add_flag("--latent-only", latent_only,
                    "only the latent errors: nothing is decoded (seconds instead of minutes); "
                    "writes predictors_latent[_SPLIT].json");
}

}  // namespace wmfc::cli

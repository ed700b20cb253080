// `wmfc train --config experiments/success.yaml`: trains the latent world model of one class
// (train.class) on the latents of the frozen tokenizer, into the run folder train.out, and ends
// with the predictor report of its validation pairs (stage::train; training/predictors.h).
// `wmfc predictors --config experiments/success.yaml [--split val]`: the same report for the
// run's best.pt on the train, val or calib split (stage::predictors).
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "pipeline/stages.h"

namespace wmfc::cli {
namespace {

void print(const stage::PredictorsResult& r) {
  std::printf("\n%s\n", r.report.markdown().c_str());
  spdlog::info("predictor report → {}", r.file.string());
}

}  // namespace

void add_train_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static RunFolderFlags run_flags;
  CLI::App* train = registry.add(
      app, "train", "train the latent world model of one class",
      [] {
        const Experiment e = load_experiment(config_path, overrides);
        const stage::TrainResult r = stage::train(e, run_flags.mode(), run_flags.overwrite);
        if (!r.complete) return;
        std::printf("trained %s world model: %lld epochs, best val_loss %.6g → %s\n",
                    to_string(e.train.video_class), static_cast<long long>(r.fit.epochs),
                    r.fit.best_score, r.fit.best_path.string().c_str());
        print(r.predictors);
      },
      kDataParallel);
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
        print(stage::predictors(e, *parse_split(split_name), latent_only));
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

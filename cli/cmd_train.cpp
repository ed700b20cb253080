// `wmfc train --config experiments/success.yaml`: trains the latent world model of one class
// (train.class) on the latents of the frozen tokenizer, into the run folder train.out, and ends
// with the predictor report of its validation pairs (training/predictors.h).
// `wmfc predictors --config experiments/success.yaml [--split val]`: the same report for the
// run's best.pt on the train, val or calib split.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/manifest.h"
#include "core/runtime.h"
#include "detect/detector.h"
#include "detect/experiment.h"
#include "models/latent_cache.h"
#include "training/predictors.h"
#include "training/trainer.h"
#include "training/world_model_task.h"

namespace wmfc::cli {
namespace fs = std::filesystem;

namespace {

// The videos of one class in `split`: train and val as `wmfc train` splits them, calib as the
// manifest lists them. Never the test split: settings are chosen without it.
std::vector<const ManifestEntry*> videos_of(const Manifest& manifest, const Experiment& e,
                                            VideoClass video_class, Split split) {
  if (split == Split::kCalib) return manifest.select(Split::kCalib, video_class);
  const VideoSplit s = split_videos(manifest, video_class, e.train.val_split, e.seed);
  return split == Split::kTrain ? s.train : s.val;
}

// The predictor report of `model` (weights from `checkpoint`) on the pairs of `split` of both
// classes; written to `file` and printed on stdout as a Markdown table.
void report_predictors(const Experiment& e, WorldModel& model,
                       const std::shared_ptr<Tokenizer>& tokenizer, LatentCache& cache,
                       const Manifest& manifest, Split split, const fs::path& checkpoint,
                       const fs::path& file, bool with_loss) {
  CompositeLoss loss(e.loss, tokenizer);
  loss->to(tokenizer->device());
  PredictorReport report;
  report.model = to_string(e.train.video_class);
  report.split = to_string(split);
  report.checkpoint = checkpoint.string();
  report.architecture = to_string(e.world_model);
  report.loss = loss->description();
  for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
    const auto videos = videos_of(manifest, e, c, split);
    if (videos.empty()) {
      spdlog::warn("predictor report: no {} videos in the {} split of {}", to_string(c),
                   to_string(split), manifest.file.string());
      continue;
    }
    const PairDataset pairs =
        load_pair_dataset(videos, cache, e.data, e.world_model.history(), with_loss);
    report.rows.push_back(evaluate_predictors(model, *tokenizer, loss, pairs, to_string(c),
                                              e.train.trainer.batch_size(), with_loss));
  }
  write_predictor_report(file, report);
  std::printf("\n%s\n", report.markdown().c_str());
  for (const PredictorRow& row : report.rows) {
    // The run's train.log keeps the figures next to the epochs.
    spdlog::info(
        "predictors, {} model on {} {} pairs: latent error persistence {:.6g}, model "
        "{:.6g} ({:.3f} x persistence){}",
        report.model, row.data, report.split, row.of(Predictor::kPersistence).latent,
        row.of(Predictor::kModel).latent, row.latent_ratio(),
        with_loss
            ? fmt::format("; loss floor {:.5g}, persistence {:.5g}, model {:.5g}",
                          row.of(Predictor::kFloor).loss, row.of(Predictor::kPersistence).loss,
                          row.of(Predictor::kModel).loss)
            : std::string());
  }
  spdlog::info("predictor report → {}", file.string());
}

}  // namespace

void add_train_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static RunFolderFlags run_flags;
  CLI::App* train = registry.add(app, "train", "train the latent world model of one class", [] {
    Experiment e = load_experiment(config_path, overrides);
    const TrainRunOptions& run = e.train;
    const Manifest manifest = load_manifest(e.data.manifest);
    const VideoSplit split = split_videos(manifest, run.video_class, run.val_split, e.seed);

    const WorldModelObjective objective = run.objective;
    // The latent objective decodes nothing: its pairs need no frames.
    const bool frames = objective == WorldModelObjective::kComposite;
    auto tokenizer = load_tokenizer(e.tokenizer);
    LatentCache cache(e.cache, tokenizer, e.data.read_options());
    PairDataset train_pairs =
        load_pair_dataset(split.train, cache, e.data, e.world_model.history(), frames);
    PairDataset val_pairs =
        load_pair_dataset(split.val, cache, e.data, e.world_model.history(), frames);

    seed_everything(e.seed);
    WorldModel model(e.world_model);
    CompositeLoss loss(e.loss, tokenizer);
    WorldModelTask task(model, tokenizer, loss, std::move(train_pairs), std::move(val_pairs),
                        to_string(run.video_class),
                        WorldModelTaskOptions().objective(objective).latent_warmup_epochs(
                            run.latent_warmup_epochs));
    task.to(resolve_device(run.device));

    const std::string architecture = world_model_architecture(e.world_model, *tokenizer);
    const FitResult fit =
        fit_in_run_folder(task, e, architecture, run_flags.mode(), run_flags.overwrite);
    std::printf("trained %s world model: %lld epochs, best val_loss %.6g → %s\n",
                to_string(run.video_class), static_cast<long long>(fit.epochs), fit.best_score,
                fit.best_path.string().c_str());

    load_model_weights(fit.best_path, *model, architecture);
    report_predictors(e, model, tokenizer, cache, manifest, Split::kVal, fit.best_path,
                      run.out / "predictors.json", /*with_loss=*/true);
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
        Experiment e = load_experiment(config_path, overrides);
        const Split split = *parse_split(split_name);
        const Manifest manifest = load_manifest(e.data.manifest);
        auto tokenizer = load_tokenizer(e.tokenizer);
        LatentCache cache(e.cache, tokenizer, e.data.read_options());
        const fs::path best = best_checkpoint(e.train.out);
        WorldModel model(e.world_model);
        load_model_weights(best, *model, world_model_architecture(e.world_model, *tokenizer));
        model->to(tokenizer->device());
        const std::string stem = latent_only ? "predictors_latent" : "predictors";
        const fs::path file =
            e.train.out /
            (split == Split::kVal ? stem + ".json" : stem + "_" + split_name + ".json");
        report_predictors(e, model, tokenizer, cache, manifest, split, best, file, !latent_only);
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

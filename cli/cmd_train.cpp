// `wmfc train --config experiments/success.yaml`: trains the latent world model of one class
// (train.class) on the latents of the frozen tokenizer, into the run folder train.out.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli/commands.h"
#include "cli/experiment.h"
#include "core/manifest.h"
#include "core/runtime.h"
#include "models/latent_cache.h"
#include "training/world_model_task.h"

namespace wmfc::cli {

void add_train_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static bool resume = false;
  static bool overwrite = false;
  CLI::App* train = registry.add(app, "train", "train the latent world model of one class", [] {
    Experiment e = load_experiment(config_path, overrides);
    const TrainRunOptions& run = e.train;
    const Manifest manifest = load_manifest(e.data.manifest);
    const VideoSplit split = split_videos(manifest, run.video_class, run.val_split, e.seed);

    auto tokenizer = load_tokenizer(e.tokenizer);
    LatentCache cache(e.cache, tokenizer, e.data.read_options());
    PairDataset train_pairs =
        load_pair_dataset(split.train, cache, e.data, e.world_model.history(), true);
    PairDataset val_pairs =
        load_pair_dataset(split.val, cache, e.data, e.world_model.history(), true);

    seed_everything(e.seed);
    WorldModel model(e.world_model);
    CompositeLoss loss(e.loss, tokenizer);
    WorldModelTask task(model, tokenizer, loss, std::move(train_pairs), std::move(val_pairs),
                        to_string(run.video_class));
    task.to(resolve_device(run.device));

    const FitResult fit = fit_in_run_folder(
        task, e, world_model_architecture(e.world_model, *tokenizer), resume, overwrite);
    std::printf("trained %s world model: %lld epochs, best val_loss %.6g → %s\n",
                to_string(run.video_class), static_cast<long long>(fit.epochs), fit.best_score,
                fit.best_path.string().c_str());
  });
  add_experiment_options(train, config_path, overrides);
  train->add_flag("--resume", resume, "continue the run in train.out from its last.pt");
  train->add_flag("--overwrite", overwrite, "replace a previous run in train.out");
}

}  // namespace wmfc::cli

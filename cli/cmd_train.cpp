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
  static RunFolderFlags run_flags;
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

    const FitResult fit =
        fit_in_run_folder(task, e, world_model_architecture(e.world_model, *tokenizer),
                          run_flags.mode(), run_flags.overwrite);
    std::printf("trained %s world model: %lld epochs, best val_loss %.6g → %s\n",
                to_string(run.video_class), static_cast<long long>(fit.epochs), fit.best_score,
                fit.best_path.string().c_str());
  });
  add_experiment_options(train, config_path, overrides);
  add_run_folder_options(train, run_flags);
}

}  // namespace wmfc::cli

// `wmfc tokenizer train|eval --config experiments/tokenizer.yaml`: trains the native tokenizer on
// unlabelled frames (train split for training, val split for validation, all classes) and
// exports the frozen checkpoint tokenizer.checkpoint; `eval` reports its reconstruction quality
// on the test split.
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/artifacts.h"
#include "core/errors.h"
#include "core/manifest.h"
#include "core/runtime.h"
#include "detect/experiment.h"
#include "training/tokenizer_task.h"
#include "training/trainer.h"

namespace wmfc::cli {
namespace {

constexpr int kQualityFrameStride = 5;  // every 5th test frame: ~2 frames/s of video

std::vector<const ManifestEntry*> split_entries(const Manifest& manifest, Split split) {
  auto entries = manifest.select(split);
  if (entries.empty()) {
    throw DataError(manifest.file.string() + ": no videos in the " + to_string(split) +
                    " split to train or assess the tokenizer on");
  }
  return entries;
}

ReconstructionQuality report_quality(const Experiment& e, const Manifest& manifest) {
  auto tokenizer = load_tokenizer(e.tokenizer);
  const FrameDataset test =
      load_frame_dataset(split_entries(manifest, Split::kTest), e.data, kQualityFrameStride);
  const ReconstructionQuality q = reconstruction_quality(*tokenizer, test);
  std::printf("tokenizer %s (%s) on %lld held-out test frames at %dx%d: PSNR %.2f dB, SSIM %.4f\n",
              e.tokenizer.checkpoint.string().c_str(), tokenizer->content_hash().c_str(),
              static_cast<long long>(q.frames), e.data.width, e.data.height, q.psnr_db, q.ssim);
  return q;
}

}  // namespace

void add_tokenizer_command(CLI::App& app, Registry& registry) {
  CLI::App* tokenizer =
      registry.add(app, "tokenizer", "train or assess the native tokenizer", nullptr);
  tokenizer->require_subcommand(1);

  static std::string config_path;
  static std::vector<std::string> overrides;
  static RunFolderFlags run_flags;
  CLI::App* train =
      registry.add(*tokenizer, "train", "train the native tokenizer and export it frozen", [] {
        Experiment e = load_experiment(config_path, overrides);
        if (e.tokenizer.backend != "native") {
          throw ConfigError(
              config_path +
              ": tokenizer.backend: only the native tokenizer is trained here, got '" +
              e.tokenizer.backend + "'");
        }
        const TrainRunOptions& run = e.train;
        const Manifest manifest = load_manifest(e.data.manifest);
        FrameDataset train_frames =
            load_frame_dataset(split_entries(manifest, Split::kTrain), e.data, run.frame_stride);
        FrameDataset val_frames = load_frame_dataset(split_entries(manifest, Split::kVal), e.data);

        seed_everything(e.seed);
        NativeAutoencoder model(e.tokenizer.native);
        TokenizerTask task(model, e.loss.reconstruction(), std::move(train_frames),
                           std::move(val_frames));
        task.to(resolve_device(run.device));

        const std::string architecture = "native_tokenizer" + e.tokenizer.native.to_json();
        const FitResult fit =
            fit_in_run_folder(task, e, architecture, run_flags.mode(), run_flags.overwrite);

        // Export the best epoch's weights as the frozen tokenizer.
        NativeAutoencoder best(e.tokenizer.native);
        load_model_weights(fit.best_path, *best, architecture);
        save_native_tokenizer(best, e.tokenizer.checkpoint,
                              "trained by wmfc tokenizer train, run " + run.out.string() +
                                  ", epoch " + std::to_string(fit.epochs));
        std::printf("trained native tokenizer: %lld epochs, best val_loss %.6g → %s\n",
                    static_cast<long long>(fit.epochs), fit.best_score,
                    e.tokenizer.checkpoint.string().c_str());
        const ReconstructionQuality q = report_quality(e, manifest);
        atomic_write_text(run.out / "quality.json",
                          nlohmann::json{{"psnr_db", q.psnr_db},
                                         {"ssim", q.ssim},
                                         {"frames", q.frames},
                                         {"resolution", {e.data.width, e.data.height}}}
                                  .dump(2) +
                              "\n");
      });
  add_experiment_options(train, config_path, overrides);
  add_run_folder_options(train, run_flags);

  static std::string eval_config;
  static std::vector<std::string> eval_overrides;
  CLI::App* eval =
      registry.add(*tokenizer, "eval", "PSNR and SSIM of the tokenizer on the test split", [] {
        const Experiment e = load_experiment(eval_config, eval_overrides);
        report_quality(e, load_manifest(e.data.manifest));
      });
  add_experiment_options(eval, eval_config, eval_overrides);
}

}  // namespace wmfc::cli

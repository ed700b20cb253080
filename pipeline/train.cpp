#include "pipeline/train.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <optional>

#include "core/artifacts.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/manifest.h"
#include "core/runtime.h"
#include "models/checkpoint.h"
#include "models/latent_cache.h"
#include "models/native_tokenizer.h"
#include "models/tokenizer_factory.h"
#include "training/world_model_task.h"

namespace wmfc {
namespace fs = std::filesystem;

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

std::vector<const ManifestEntry*> videos_of(const Manifest& manifest, const Experiment& e,
                                            VideoClass video_class, Split split) {
  if (split == Split::kCalib) return manifest.select(Split::kCalib, video_class);
  const VideoSplit s = split_videos(manifest, video_class, e.train.val_split, e.seed);
  return split == Split::kTrain ? s.train : s.val;
}

}  // namespace

TokenizerQuality tokenizer_quality(const Experiment& e) {
  const Manifest manifest = load_manifest(e.data.manifest);
  auto tokenizer = load_tokenizer(e.tokenizer);
  const FrameDataset test =
      load_frame_dataset(split_entries(manifest, Split::kTest), e.data, kQualityFrameStride);
  return {tokenizer->content_hash(), reconstruction_quality(*tokenizer, test)};
}

TokenizerRun train_tokenizer(const Experiment& e, ResumeMode resume, bool overwrite) {
  if (e.tokenizer.backend != "native") {
    throw ConfigError(e.file.string() +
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
  TokenizerRun out;
  out.fit = fit_in_run_folder(task, e, architecture, resume, overwrite);
  if (!is_main_process()) return out;  // rank 0 exports and assesses the tokenizer

  // The best epoch's weights become the frozen tokenizer.
  NativeAutoencoder best(e.tokenizer.native);
  load_model_weights(out.fit.best_path, *best, architecture);
  save_native_tokenizer(best, e.tokenizer.checkpoint,
                        "trained by wmfc tokenizer train, run " + run.out.string() + ", epoch " +
                            std::to_string(out.fit.epochs));
  out.quality = tokenizer_quality(e);
  const ReconstructionQuality& q = out.quality.quality;
  atomic_write_text(run.out / "quality.json",
                    nlohmann::json{{"psnr_db", q.psnr_db},
                                   {"ssim", q.ssim},
                                   {"frames", q.frames},
                                   {"resolution", {e.data.width, e.data.height}}}
                            .dump(2) +
                        "\n");
  return out;
}

FitResult train_world_model(const Experiment& e, ResumeMode resume, bool overwrite) {
  const TrainRunOptions& run = e.train;
  const Manifest manifest = load_manifest(e.data.manifest);
  const VideoSplit split = split_videos(manifest, run.video_class, run.val_split, e.seed);
  // The latent objective decodes nothing: its pairs need no frames.
  const bool frames = run.objective == WorldModelObjective::kComposite;
  auto tokenizer = load_tokenizer(e.tokenizer);
  LatentCache cache(e.cache, tokenizer, e.data.read_options());
  // Data parallel: rank 0 fills a cold cache; the other ranks then read it.
  std::optional<PairDataset> train_pairs;
  std::optional<PairDataset> val_pairs;
  std::optional<PairDataset> contrast_train, contrast_val;
  main_process_first([&] {
    train_pairs = load_pair_dataset(split.train, cache, e.data, e.world_model.history(), frames);
    val_pairs = load_pair_dataset(split.val, cache, e.data, e.world_model.history(), frames);
    if (run.contrast_weight > 0 || run.head_weight > 0) {
      // The other class's train and val videos (the split its own model trains on), from the
      // pair at which an observer can tell their class: the contrast term's outliers and the
      // class head's negatives.
      const VideoClass other =
          run.video_class == VideoClass::kSuccess ? VideoClass::kFailure : VideoClass::kSuccess;
      const VideoSplit other_split = split_videos(manifest, other, run.val_split, e.seed);
      contrast_train = load_pair_dataset(other_split.train, cache, e.data, e.world_model.history(),
                                         false, PairsFrom::kOnset);
      contrast_val = load_pair_dataset(other_split.val, cache, e.data, e.world_model.history(),
                                       false, PairsFrom::kOnset);
    }
  });

  seed_everything(e.seed);
  WorldModel model(e.world_model);
  CompositeLoss loss(e.loss, tokenizer);
  WorldModelTask task(model, tokenizer, loss, std::move(*train_pairs), std::move(*val_pairs),
                      to_string(run.video_class),
                      WorldModelTaskOptions()
                          .objective(run.objective)
                          .latent_warmup_epochs(run.latent_warmup_epochs)
                          .contrast_weight(run.contrast_weight)
                          .contrast_factor(run.contrast_factor)
                          .head_weight(run.head_weight));
  if (contrast_train) task.set_contrast_pairs(std::move(*contrast_train), std::move(*contrast_val));
  task.to(resolve_device(run.device));
  return fit_in_run_folder(task, e, world_model_architecture(e.world_model, *tokenizer), resume,
                           overwrite);
}

PredictorReport predictor_report(const Experiment& e, const fs::path& checkpoint, Split split,
                                 bool with_loss) {
  const Manifest manifest = load_manifest(e.data.manifest);
  auto tokenizer = load_tokenizer(e.tokenizer);
  LatentCache cache(e.cache, tokenizer, e.data.read_options());
  WorldModel model(e.world_model);
  load_model_weights(checkpoint, *model, world_model_architecture(e.world_model, *tokenizer));
  model->to(tokenizer->device());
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
  return report;
}

}  // namespace wmfc

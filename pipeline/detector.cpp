#include "pipeline/detector.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

#include "calibration/frame_stats.h"
#include "core/artifacts.h"
#include "core/errors.h"
#include "core/parallel.h"
#include "core/runtime.h"
#include "core/tensor.h"
#include "core/video.h"
#include "models/checkpoint.h"
#include "models/tokenizer_factory.h"
#include "training/train_options.h"

namespace wmfc {
namespace fs = std::filesystem;

PairScorer& DetectorModels::scorer(VideoClass model) const {
  return model == VideoClass::kFailure ? *failure : *success;
}

fs::path best_checkpoint(const fs::path& run) {
  const fs::path best = run / "best.pt";
  if (!fs::exists(best)) {
    throw UsageError(run.string() + ": no trained world model (best.pt) in this run folder; run " +
                     "`wmfc train` first or set calibration.success_run / failure_run");
  }
  return best;
}

std::string scoring_config_hash(const Experiment& e) {
  // Whole sections, so that an option added to one of them later cannot be missed here. Paths
  // (the manifest, the checkpoints, the bands) say where files lie: the models are hashed by
  // content, and the same bands must score any manifest. The calibrated quantiles are levels
  // the bands are written at, not a part of the scores.
  return hash_text(e.config.resolved_yaml_of(
      {"data", "tokenizer", "world_model", "loss", "calibration"}, {"calibration.quantiles"}));
}

namespace {

std::shared_ptr<PairScorer> load_scorer(const Experiment& e, const std::shared_ptr<Tokenizer>& tok,
                                        VideoClass model_class, const fs::path& run,
                                        const std::vector<std::string>& metrics,
                                        std::string& hash) {
  const fs::path checkpoint = best_checkpoint(run);
  WorldModel model(e.world_model);
  const std::string resolved =
      load_model_weights(checkpoint, *model, world_model_architecture(e.world_model, *tok));
  // The run must have trained the class it is used for.
  const Config trained = Config::parse(resolved, checkpoint.string());
  const VideoClass trained_class =
      train_options_from(trained.root().child("train"), 0, {}).video_class;
  if (trained_class != model_class) {
    throw UsageError(checkpoint.string() + ": this is the world model of class '" +
                     to_string(trained_class) + "', but it is configured as the " +
                     to_string(model_class) + " model");
  }
  model->to(tok->device());
  hash = hash_file(checkpoint);
  spdlog::info("{} model: {} (hash {})", to_string(model_class), checkpoint.string(), hash);
  const InferencePrecision precision = e.calibration.options.tokenizer_precision;
  LossOptions loss = e.loss;
  loss.perceptual().precision(precision);  // the perceptual term of training_loss
  auto scorer = std::make_shared<PairScorer>(model, tok, CompositeLoss(loss, tok), metrics,
                                             e.calibration.options.latent_std_window,
                                             e.cache.batch_size, precision);
  scorer->set_reader_resolution(e.calibration.options.reader_resolution);
  scorer->set_reader_rim(e.calibration.options.reader_rim);
  scorer->set_model_class(model_class);
  return scorer;
}

}  // namespace

DetectorModels load_detector_models(const Experiment& e, const std::vector<std::string>& metrics) {
  DetectorModels m;
  m.tokenizer = load_tokenizer(e.tokenizer);
  spdlog::info("tokenizer: {}", m.tokenizer->description());
  m.provenance.config = scoring_config_hash(e);
  m.provenance.tokenizer = m.tokenizer->content_hash();
  m.success = load_scorer(e, m.tokenizer, VideoClass::kSuccess, e.calibration.success_run, metrics,
                          m.provenance.success_model);
  m.failure = load_scorer(e, m.tokenizer, VideoClass::kFailure, e.calibration.failure_run, metrics,
                          m.provenance.failure_model);
  return m;
}

void attach_statistics(DetectorModels& models, const Bands& bands) {
  for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
    PairScorer& scorer = models.scorer(c);
    if (scorer.needs_latent_statistics()) {
      scorer.set_latent_statistics(bands.statistics(c, "latent"));
    }
    if (scorer.needs_frame_features()) {
      scorer.set_frame_statistics(bands.statistics(c, "frame_stats"));
    }
  }
}

DetectorModels open_detector(const Bands& bands, const std::vector<std::string>& metrics,
                             const Experiment& e) {
  DetectorModels models = load_detector_models(e, metrics);
  check_provenance(bands, models.provenance);
  attach_statistics(models, bands);
  return models;
}

DetectorModels open_detector(const Bands& bands, const std::vector<std::string>& metrics) {
  return open_detector(bands, metrics, experiment_of(bands));
}

void log_threshold_notes(const Bands& bands, const std::vector<std::string>& metrics,
                         const std::vector<double>& quantiles) {
  for (const ThresholdNote& note : infinite_threshold_notes(bands, metrics, quantiles)) {
    if (note.detectors) {
      spdlog::warn("{}", note.text);
    } else {
      spdlog::info("{}", note.text);
    }
  }
}

Experiment experiment_of(const Bands& bands) {
  if (bands.experiment.empty()) {
    throw DataError(bands.file.string() +
                    ": records no experiment; run `wmfc calibrate` again with this wmfc");
  }
  const fs::path base = bands.experiment_paths_relative
                            ? fs::absolute(bands.file).lexically_normal().parent_path()
                            : fs::path();
  return experiment_from(
      Config::parse(bands.experiment, bands.file.string() + " (recorded experiment)", base),
      bands.file);
}

ScoringVideo load_scoring_video(const ManifestEntry& entry, LatentCache& cache,
                                const DataOptions& data, bool frames, bool features,
                                std::optional<ReaderResolution> readings, bool reader_rim) {
  ScoringVideo v;
  const bool model_readings = readings == ReaderResolution::kModel;
  const bool pixels = frames || features || model_readings;  // at data.resolution
  // A cold cache decodes the video to encode it: those frames are the pixels, decoded once.
  std::vector<cv::Mat> decoded;
  v.latents = cache.latents(entry, pixels ? &decoded : nullptr);
  // The scorer would refuse it too, without naming the video.
  if (v.latents.size(0) < 2) {
    throw DataError(fmt::format(
        "{} ({}): {} kept frame{}; a trajectory needs two or more to be scored (data.skip = {})",
        entry.path.string(), entry.id, v.latents.size(0), v.latents.size(0) == 1 ? "" : "s",
        data.skip));
  }
  const auto check_count = [&](const std::vector<cv::Mat>& read) {
    if (static_cast<std::int64_t>(read.size()) != v.latents.size(0)) {
      throw DataError(entry.path.string() + ": " + std::to_string(read.size()) + " frames but " +
                      std::to_string(v.latents.size(0)) + " cached latents (stale latent cache?)");
    }
  };
  if (readings == ReaderResolution::kSource) {
    VideoReadOptions source = data.read_options();
    source.width = source.height = 0;  // the frames as decoded, before data.resolution's resize
    const std::vector<cv::Mat> full = read_video(entry.path, source).frames;
    check_count(full);
    v.readings = reader_scores(full, reader_rim);
    // The frames at data.resolution are these, resized as read_video resizes them: one decode.
    if (pixels && decoded.empty()) {
      decoded.reserve(full.size());
      for (const cv::Mat& frame : full) {
        decoded.push_back(compress_frame(frame, data.width, data.height));
      }
    }
  }
  if (pixels) {
    if (decoded.empty()) decoded = read_video(entry.path, data.read_options()).frames;
    check_count(decoded);
    if (frames) v.frames = frames_to_bytes(decoded);
    if (features) v.features = frame_stats_features(decoded);
    if (model_readings) v.readings = reader_scores(decoded, reader_rim);
  }
  return v;
}

void for_each_video(
    const std::vector<const ManifestEntry*>& videos, int workers, Progress& progress,
    const std::function<void(std::size_t index, const ManifestEntry& video)>& task) {
  const auto n = static_cast<std::int64_t>(videos.size());
  const int threads = std::max(1, threads_in_use());
  const int count = static_cast<int>(
      std::max<std::int64_t>(1, std::min<std::int64_t>(workers > 0 ? workers : threads, n)));
  const int threads_per_worker = std::max(1, threads / count);
  spdlog::debug("{} videos, {} at once ({} thread{} each)", n, count, threads_per_worker,
                threads_per_worker == 1 ? "" : "s");
  parallel_for_each(
      n, count, threads_per_worker,
      [&](std::int64_t i) {
        const auto index = static_cast<std::size_t>(i);
        task(index, *videos[index]);
      },
      &progress);
}

}  // namespace wmfc

#include "calibration/scorer.h"

#include <algorithm>
#include <utility>

#include "calibration/scores.h"
#include "core/errors.h"
#include "core/tensor.h"

namespace wmfc {

namespace {

std::vector<double> to_vector(const torch::Tensor& values) {
  const torch::Tensor v = values.detach().to(torch::kCPU, torch::kFloat64).contiguous().reshape(-1);
  return std::vector<double>(v.data_ptr<double>(), v.data_ptr<double>() + v.numel());
}

bool uses(const std::vector<Metric>& metrics, Metric metric) {
  return std::find(metrics.begin(), metrics.end(), metric) != metrics.end();
}

// A score the batch carries already, computed over a window of the video (latent_std, reader).
const std::vector<double>& carried(const std::vector<double>& values, std::int64_t pairs,
                                   const std::string& key) {
  if (static_cast<std::int64_t>(values.size()) != pairs) {
    throw RuntimeError("scorer: " + key + " needs one value per pair");
  }
  return values;
}

}  // namespace

PairScorer::PairScorer(WorldModel model, std::shared_ptr<Tokenizer> tokenizer, CompositeLoss loss,
                       std::vector<std::string> metrics, std::int64_t latent_std_window,
                       std::int64_t batch_size, InferencePrecision precision)
    : model_(std::move(model)),
      tokenizer_(std::move(tokenizer)),
      loss_(std::move(loss)),
      metrics_(std::move(metrics)),
      latent_std_window_(latent_std_window),
      batch_size_(std::max<std::int64_t>(1, batch_size)),
      precision_(precision) {
  for (const auto& key : metrics_) {
    const std::optional<Metric> metric = parse_metric(key);
    if (!metric) throw RuntimeError("scorer: unknown metric '" + key + "'");
    parsed_.push_back(*metric);
  }
  if (uses(parsed_, Metric::kClassHead) && !model_->options.class_head()) {
    throw ConfigError(
        "class_head needs a world model with a class head (world_model.class_head: true), got " +
        to_string(model_->options));
  }
  model_->eval();
  if (loss_) loss_->eval();
}

void PairScorer::set_latent_statistics(LatentStatistics statistics) {
  if (needs_neighbours() && statistics.neighbours() == 0) {
    throw ConfigError(
        "knn_distance needs latent statistics with a kNN bank, but these have none: calibrate "
        "again with knn_distance in calibration.metrics");
  }
  if (uses(parsed_, Metric::kPcaResidual) && statistics.full()) {
    throw ConfigError("pca_residual needs a PCA subspace, but the latent statistics span all " +
                      std::to_string(statistics.dim()) + " dims; set calibration.pca_dims below " +
                      std::to_string(statistics.dim()) +
                      " or drop pca_residual from calibration.metrics");
  }
  latent_stats_ = std::move(statistics);
}

void PairScorer::set_frame_statistics(LatentStatistics statistics) {
  frame_stats_ = std::move(statistics);
}

bool PairScorer::needs_frames() const {
  return uses(parsed_, Metric::kReconstructionError) || uses(parsed_, Metric::kTrainingLoss) ||
         (needs_readings() && reader_resolution_ == ReaderResolution::kModel);
}

bool PairScorer::needs_frame_features() const {
  return uses(parsed_, Metric::kFrameStats);
}

bool PairScorer::needs_latent_statistics() const {
  return uses(parsed_, Metric::kMahalanobis) || uses(parsed_, Metric::kPcaResidual) ||
         uses(parsed_, Metric::kL2ToMean) || uses(parsed_, Metric::kCosineToMean) ||
         needs_neighbours();
}

bool PairScorer::needs_readings() const {
  return uses(parsed_, Metric::kReader) || uses(parsed_, Metric::kReaderDirected);
}

bool PairScorer::needs_neighbours() const {
  return uses(parsed_, Metric::kKnnDistance);
}

PairScores PairScorer::score_pairs(const PairBatch& batch) const {
  torch::NoGradGuard no_grad;
  const torch::Device device = tokenizer_->device();
  const torch::Tensor z_next = batch.next_latent.to(device);
  const std::int64_t b = z_next.size(0);
  PairScores out;

  const WorldModelOutput forward = model_->forward(batch.history.to(device));
  const torch::Tensor& predicted = forward.next_latent;
  torch::Tensor frame;
  torch::Tensor next_frame;
  if (needs_frames()) {
    if (!batch.next_frame.defined()) throw RuntimeError("scorer: the frames were not loaded");
    next_frame = batch.next_frame.to(device);
    // x̂_{t+1} only for the scores that compare it (the reader reads x_{t+1} alone).
    if (uses(parsed_, Metric::kReconstructionError) || uses(parsed_, Metric::kTrainingLoss)) {
      frame = tokenizer_->decode_values(predicted, precision_);
    }
  }
  const auto flat = [&](const torch::Tensor& z) { return z.reshape({b, -1}); };
  const auto stats = [&]() -> const LatentStatistics& {
    if (!latent_stats_) throw RuntimeError("scorer: latent statistics were not set");
    return *latent_stats_;
  };

  for (std::size_t m = 0; m < metrics_.size(); ++m) {
    const std::string& key = metrics_[m];
    switch (parsed_[m]) {
      case Metric::kReconstructionError:
        out[key] = to_vector(mean_squared_error(frame, next_frame));
        break;
      case Metric::kLatentPredError:
        out[key] = to_vector(mean_squared_error(predicted, z_next));
        break;
      case Metric::kLatentPredRatio:
        out[key] = to_vector(
            reference_corrected_error(predicted, newest_latent(batch.history.to(device)), z_next));
        break;
      case Metric::kLatentStd:
        out[key] = carried(batch.latent_std, b, key);
        break;
      case Metric::kMahalanobis:
        out[key] = to_vector(stats().mahalanobis(flat(z_next)));
        break;
      case Metric::kPcaResidual:
        out[key] = to_vector(stats().pca_residual(flat(z_next)));
        break;
      case Metric::kL2ToMean:
        out[key] = to_vector(stats().l2_to_mean(flat(z_next)));
        break;
      case Metric::kCosineToMean:
        out[key] = to_vector(stats().cosine_to_mean(flat(z_next)));
        break;
      case Metric::kKnnDistance:
        out[key] = to_vector(stats().knn_distance(flat(z_next), batch.bank_video));
        break;
      case Metric::kClassHead:
        out[key] = to_vector(class_head_score(forward.class_logit));
        break;
      case Metric::kReader:
        out[key] = carried(batch.reader, b, key);
        break;
      case Metric::kReaderDirected: {
        if (!model_class_) throw RuntimeError("scorer: reader_directed needs the model's class");
        std::vector<double> r = carried(batch.reader, b, key);
        if (*model_class_ == VideoClass::kFailure) {
          for (double& v : r)
            v = 1.0 - v;  // the mean confidence: a readable gauge is evidence against failure
        }
        out[key] = std::move(r);
        break;
      }
      case Metric::kTrainingLoss: {
        LossInputs inputs;
        inputs.predicted_frame = frame;
        inputs.next_frame = next_frame;
        inputs.current_frame = batch.current_frame.to(device);
        inputs.predicted_latent = predicted;
        inputs.next_latent = z_next;
        out[key] = to_vector(loss_->forward(inputs, Reduction::kNone).total);
        break;
      }
      case Metric::kFrameStats: {
        if (!frame_stats_) throw RuntimeError("scorer: frame statistics were not set");
        if (!batch.next_frame_features.defined()) {
          throw RuntimeError("scorer: frame_stats needs the frame features");
        }
        out[key] = to_vector(frame_stats_->mahalanobis(batch.next_frame_features));
        break;
      }
    }
  }
  return out;
}

torch::Tensor PairScorer::history_of(const torch::Tensor& latents, std::int64_t t) const {
  return history_window(latents, t, history());
}

PairBatch PairScorer::pair_batch(const torch::Tensor& latents, std::int64_t t0, std::int64_t t1,
                                 const torch::Tensor& frames) const {
  PairBatch batch;
  if (history() == 1) {
    batch.history = latents.slice(0, t0, t1);
  } else {
    std::vector<torch::Tensor> rows;
    for (std::int64_t t = t0; t < t1; ++t)
      rows.push_back(history_of(latents, t));
    batch.history = torch::stack(rows);
  }
  batch.next_latent = latents.slice(0, t0 + 1, t1 + 1);
  if (frames.defined()) {
    batch.current_frame = bytes_to_unit(frames.slice(0, t0, t1));
    batch.next_frame = bytes_to_unit(frames.slice(0, t0 + 1, t1 + 1));
  }
  return batch;
}

PairScores PairScorer::score_video(const torch::Tensor& latents, const torch::Tensor& frames,
                                   const torch::Tensor& features, std::int64_t bank_video,
                                   const std::vector<double>& frame_readings) const {
  if (!latents.defined() || latents.dim() != 4 || latents.size(0) < 2) {
    throw DataError("scoring needs latents [T,C,h,w] with T >= 2 frames, got " +
                    (latents.defined() ? c10::str(latents.sizes()) : std::string("none")));
  }
  const std::int64_t pairs = latents.size(0) - 1;
  if (needs_frames() && (!frames.defined() || frames.size(0) != latents.size(0))) {
    throw DataError("scoring: " + std::to_string(latents.size(0)) + " latents but " +
                    std::to_string(frames.defined() ? frames.size(0) : 0) +
                    " frames (stale latent cache?)");
  }
  const bool std_needed = uses(parsed_, Metric::kLatentStd);
  const std::vector<double> stds =
      std_needed ? latent_std_scores(latents, latent_std_window_) : std::vector<double>{};

  if (needs_readings() && !frame_readings.empty() &&
      static_cast<std::int64_t>(frame_readings.size()) != latents.size(0)) {
    throw DataError("scoring: " + std::to_string(latents.size(0)) + " latents but " +
                    std::to_string(frame_readings.size()) + " frame readings");
  }
  if (needs_readings() && frame_readings.empty() &&
      reader_resolution_ == ReaderResolution::kSource) {
    throw RuntimeError(
        "scoring: the reader reads the source frames (calibration.reader_resolution: source), "
        "and only the frames at data.resolution were given: pass the source frames' readings");
  }
  const std::vector<double> readings =
      needs_readings()
          ? windowed_reader_scores(
                frame_readings.empty() ? reader_scores(frames, reader_rim_) : frame_readings,
                latent_std_window_)
          : std::vector<double>{};

  PairScores out;
  for (std::int64_t t0 = 0; t0 < pairs; t0 += batch_size_) {
    const std::int64_t t1 = std::min(pairs, t0 + batch_size_);
    PairBatch batch = pair_batch(latents, t0, t1, needs_frames() ? frames : torch::Tensor());
    if (needs_frame_features()) batch.next_frame_features = features.slice(0, t0 + 1, t1 + 1);
    if (std_needed) batch.latent_std.assign(stds.begin() + t0, stds.begin() + t1);
    if (needs_readings()) batch.reader.assign(readings.begin() + t0, readings.begin() + t1);
    batch.bank_video = bank_video;
    for (auto& [key, values] : score_pairs(batch)) {
      auto& all = out[key];
      all.insert(all.end(), values.begin(), values.end());
    }
  }
  return out;
}

}  // namespace wmfc

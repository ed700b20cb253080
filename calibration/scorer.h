// The per-pair anomaly scores of one world model (DESIGN §4 "Scores"): the single implementation
// behind `wmfc calibrate`, `wmfc eval`, `wmfc monitor` and `wmfc serve`.
//
// For frame pair t (x_t, x_{t+1}): ẑ_{t+1} = W(z_t), x̂_{t+1} = D(ẑ_{t+1}) through the frozen
// decoder (in float32 or bfloat16, see the constructor), and each requested metric of scores.h. A
// whole video is scored in batches of pairs; the live monitor scores one pair at a time through the
// same score_pairs().
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calibration/scores.h"
#include "calibration/statistics.h"
#include "core/manifest.h"
#include "losses/composite.h"
#include "models/tokenizer.h"
#include "models/world_model.h"

namespace wmfc {

// A batch of B frame pairs. Fields a scorer's metrics do not use may stay undefined.
struct PairBatch {
  torch::Tensor history;              // [B,C,h,w] (k = 1) or [B,k,C,h,w], oldest first: z_t last
  torch::Tensor next_latent;          // z_{t+1}, [B,C,h,w]
  torch::Tensor current_frame;        // x_t, [B,3,H,W] in [-1,1]
  torch::Tensor next_frame;           // x_{t+1}, [B,3,H,W] in [-1,1]
  torch::Tensor next_frame_features;  // frame statistics of x_{t+1}, [B,7] float64
  std::vector<double> latent_std;     // latent_std of each pair (depends on the window only)
  std::vector<double> reader;         // the reader score of each pair (the same window)
  // knn_distance: the video of the latent statistics' bank these pairs come from, whose rows
  // do not count as neighbours (LatentStatistics::knn_distance); -1 for any other video.
  std::int64_t bank_video = -1;
};

// Per metric key, one score per frame pair.
using PairScores = std::map<std::string, std::vector<double>>;

class PairScorer {
 public:
  // `metrics`: score keys (scores.h). `loss` is only used by training_loss. `precision`: the
  // arithmetic of x̂_{t+1} = D(ẑ_{t+1}) (calibration.tokenizer_precision; the perceptual term of
  // training_loss takes it from `loss`, see load_detector_models).
  PairScorer(WorldModel model, std::shared_ptr<Tokenizer> tokenizer, CompositeLoss loss,
             std::vector<std::string> metrics, std::int64_t latent_std_window,
             std::int64_t batch_size = 32,
             InferencePrecision precision = InferencePrecision::kFloat32);

  // Statistics the distance scores need (mahalanobis, pca_residual, l2_to_mean, cosine_to_mean,
  // knn_distance: latent; frame_stats: frame). RuntimeError at scoring time when a needed one is
  // missing; ConfigError when pca_residual is scored and the latent statistics have no PCA
  // subspace, or knn_distance and they have no bank.
  void set_latent_statistics(LatentStatistics statistics);
  void set_frame_statistics(LatentStatistics statistics);
  // The frames the reader score reads (calibration.reader_resolution; default kModel). With
  // kSource score_video needs the source frames' readings (`frame_readings`): the scorer only
  // sees the frames at data.resolution.
  void set_reader_resolution(ReaderResolution resolution) { reader_resolution_ = resolution; }
  ReaderResolution reader_resolution() const { return reader_resolution_; }
  // Whether the reader score weighs each frame's confidence by its dial's rim support
  // (calibration.reader_rim; reader_scores). Default false.
  void set_reader_rim(bool rim) { reader_rim_ = rim; }
  bool reader_rim() const { return reader_rim_; }
  // The class this scorer's world model was trained on: reader_directed turns the reading
  // against it. RuntimeError at scoring time when reader_directed is scored and it is unset.
  void set_model_class(VideoClass model_class) { model_class_ = model_class; }

  bool needs_frames() const;  // reconstruction_error, training_loss, reader at data.resolution
  bool needs_frame_features() const;  // frame_stats
  bool needs_latent_statistics() const;
  bool needs_neighbours() const;  // knn_distance: the latent statistics keep their bank
  bool needs_readings() const;    // reader: PairBatch::reader
  const std::vector<std::string>& metrics() const { return metrics_; }
  std::int64_t history() const { return model_->options.history(); }
  std::int64_t latent_std_window() const { return latent_std_window_; }

  // Scores of one batch of pairs: per metric, B values.
  PairScores score_pairs(const PairBatch& batch) const;

  // Scores of one video's T−1 pairs. latents [T,C,h,w] float32 (T >= 2); frames [T,3,H,W]
  // uint8 RGB when needs_frames(); features [T,7] when needs_frame_features(). With history
  // k > 1 the first pairs see z_0 repeated in place of the latents before the video started,
  // as in training (history_window, models/world_model.h). `bank_video`: PairBatch::bank_video.
  // `frame_readings`: the reader's score of each frame when the caller has them already, as
  // eval does for both models at once; empty: read here from `frames` (kModel only).
  PairScores score_video(const torch::Tensor& latents, const torch::Tensor& frames,
                         const torch::Tensor& features, std::int64_t bank_video = -1,
                         const std::vector<double>& frame_readings = {}) const;

  // The history input of pair t from latents [T,...]: z_{t-k+1} … z_t, clamped at z_0
  // (history_window with this scorer's k).
  torch::Tensor history_of(const torch::Tensor& latents, std::int64_t t) const;

  // The batch of pairs t0 … t1−1 (0 <= t0 < t1 < T) of latents [T,C,h,w]: each pair's history
  // (this scorer's k) and z_{t+1}; with `frames` [T,3,H,W] uint8 (defined) also x_t and x_{t+1}.
  // score_video and the live classifier (eval/inspection_engine.h) both build their batches here.
  PairBatch pair_batch(const torch::Tensor& latents, std::int64_t t0, std::int64_t t1,
                       const torch::Tensor& frames = {}) const;

 private:
  // Forward passes in eval mode under NoGradGuard do not change the modules, so scoring is
  // const (and safe from several threads); LibTorch's forward() is not const-qualified.
  mutable WorldModel model_;
  std::shared_ptr<Tokenizer> tokenizer_;
  mutable CompositeLoss loss_;
  std::vector<std::string> metrics_;
  std::vector<Metric> parsed_;  // metrics_, parsed once (parallel to it)
  std::int64_t latent_std_window_;
  ReaderResolution reader_resolution_ = ReaderResolution::kModel;
  bool reader_rim_ = false;
  std::optional<VideoClass> model_class_;
  std::int64_t batch_size_;
  InferencePrecision precision_;
  std::optional<LatentStatistics> latent_stats_;
  std::optional<LatentStatistics> frame_stats_;
};

}  // namespace wmfc

// Anomaly scores (DESIGN §4 "Scores"): keys, table labels and the model-independent per-pair
// formulas. Frame pair t = (x_t, x_{t+1}); higher = more anomalous; a trajectory's score is the
// maximum over its pairs, and detection works on the running maximum.
//
// Which tensor feeds which score (the scoring loop lives with the world model):
//   reconstruction_error  mean_squared_error(x̂_{t+1}, x_{t+1})            pixels in [-1,1]
//   latent_pred_error     mean_squared_error(ẑ_{t+1}, z_{t+1})
//   latent_pred_ratio     reference_corrected_error(ẑ_{t+1}, z_t, z_{t+1}): the same error against
//                         persistence's (ẑ = z_t), in log units
//   latent_std            latent_std_scores(z, window)                    statistics.h
//   mahalanobis           LatentStatistics::mahalanobis(z_{t+1})          statistics.h (T²)
//   pca_residual          LatentStatistics::pca_residual(z_{t+1})         statistics.h (SPE/Q)
//   l2_to_mean            LatentStatistics::l2_to_mean(z_{t+1})
//   cosine_to_mean        LatentStatistics::cosine_to_mean(z_{t+1})
//   knn_distance          LatentStatistics::knn_distance(z_{t+1})         statistics.h (k-th NN)
//   class_head            class_head_score(logit of W(z_t)): −log P(own class | z_t), with a
//                         world model that has a class head (models/world_model.h)
//   training_loss         the composite loss of the pair (losses/)
//   reader                the mean of reader_scores over the latent_std window of frames
//                         ending at x_{t+1}: 1 − the gauge reader's confidence, 1 when it cannot
//                         read a frame (reading/reader.h; no model)
//   reader_directed       reader for the success model, 1 − reader for the failure model: the
//                         reading as evidence against the model's class (unreadable against
//                         success, readable against failure)
//   frame_stats           frame_stats_scores(frames, stats)               frame_stats.h (no model)
#pragma once

#include <torch/types.h>

#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

namespace wmfc {

enum class Metric {
  kReconstructionError,
  kLatentPredError,
  kLatentStd,
  kMahalanobis,
  kPcaResidual,  // beyond the paper: SPE/Q, the part of z outside the PCA subspace
  kL2ToMean,
  kCosineToMean,
  kTrainingLoss,
  kLatentPredRatio,  // beyond the paper: the latent prediction error corrected by persistence's
  kKnnDistance,      // beyond the paper: distance to the k-th nearest training latent
  kClassHead,        // beyond the paper: the world model's class head, −log P(own class)
  kReader,           // beyond the paper: the gauge reader's own confidence (no model)
  kReaderDirected,   // beyond the paper: the same, turned against the model's class
  kFrameStats,       // baseline: frame statistics, no world model
};

// All metrics in table order (the paper's seven with the PCA residual beside Mahalanobis, the
// latent prediction ratio, the kNN distance, the class head and the reader, then the baseline).
const std::vector<Metric>& all_metrics();
// The default list: all_metrics() without class_head (only a world model with a class head
// scores it), reader and reader_directed (they read every frame, about 2 ms a frame at 256x144
// on one core, 2.6 times that at 640x360).
const std::vector<Metric>& default_metrics();
const char* metric_key(Metric metric);    // "latent_pred_error"
const char* metric_label(Metric metric);  // "Latent pred. error", as in the paper's tables
std::optional<Metric> parse_metric(const std::string& key);
// Table label for a key; the key itself when it is not a known metric.
std::string metric_label(const std::string& key);
// Position in table order (unknown keys after all known ones).
int metric_order(const std::string& key);

// Per-sample mean squared error: predicted/target [B,...] of equal shape → [B] float64.
torch::Tensor mean_squared_error(const torch::Tensor& predicted, const torch::Tensor& target);

// The reference-corrected prediction error (a likelihood ratio in the sense of Ren et al. 2019 and
// Serrà et al. 2020) of each sample: log(MSE(predicted, target) + ε) − log(MSE(reference, target)
// + ε), ε = kReferenceEpsilon. A frame with less detail (blur, low light) lowers both errors alike;
// what is left is how much better (< 0) or worse (> 0) than the reference the model predicts.
// predicted/reference/target [B,...] of equal shape → [B] float64.
constexpr double kReferenceEpsilon = 1e-8;
torch::Tensor reference_corrected_error(const torch::Tensor& predicted,
                                        const torch::Tensor& reference,
                                        const torch::Tensor& target);

// The class head's score of each pair: −log σ(logit) = softplus(−logit), computed without
// overflow for any logit. logit [B] → [B] float64.
torch::Tensor class_head_score(const torch::Tensor& logit);

// The reader's score of each frame: 1 − confidence when the gauge reader reads it (the dial
// found in the frame, reading/reader.h with its default options), 1 when it refuses. With
// `weigh_by_rim` (calibration.reader_rim) the confidence is weighed by the share of the dial's
// rim that shows (reading::FoundDial::rim_support): 1 − confidence × rim_support, so a reading
// through an occluder over the bezel counts for less.
// frames [B,3,H,W] uint8 RGB (as videos are loaded) → one value per frame.
std::vector<double> reader_scores(const torch::Tensor& frames, bool weigh_by_rim = false);
// The same, of frames as read_video decodes them (8-bit BGR, any size): at data.resolution, or
// the source frames before its resize (calibration.reader_resolution: source). DataError
// naming the frame when one is not 8-bit BGR.
std::vector<double> reader_scores(const std::vector<cv::Mat>& bgr_frames,
                                  bool weigh_by_rim = false);

// Which frames the reader score reads (`calibration.reader_resolution`): the frames the world
// models see, at data.resolution (kModel), or the frames as the video or camera gives them
// (kSource), before that resize.
enum class ReaderResolution { kModel, kSource };
// The `reader` score of pair t from the per-frame values r of one video: the mean of
// r_{max(0, t+2−w)} … r_{t+1}, the frames of latent_std's window (w >= 1). One value per pair.
std::vector<double> windowed_reader_scores(const std::vector<double>& per_frame,
                                           std::int64_t window);

// Running maximum m_t = max(s_0 … s_t). DataError when a score is NaN.
std::vector<double> running_max(const std::vector<double>& pair_scores);
// A trajectory's score: the maximum over its pairs. DataError when empty or NaN.
double trajectory_score(const std::vector<double>& pair_scores);
// The minimum over its pairs, the lower tail of a two-sided test. DataError when empty or NaN.
double trajectory_minimum(const std::vector<double>& pair_scores);

}  // namespace wmfc

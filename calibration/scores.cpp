#include "calibration/scores.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "core/errors.h"
#include "reading/reader.h"

namespace wmfc {

namespace {

// Σ (a_i − b_i)² in double, with eight independent partial sums so that the loop vectorises.
double sum_of_squared_differences(const float* a, const float* b, std::int64_t n) {
  constexpr std::int64_t kLanes = 8;
  double partial[kLanes] = {};
  std::int64_t i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (std::int64_t j = 0; j < kLanes; ++j) {
      const double d = static_cast<double>(a[i + j]) - static_cast<double>(b[i + j]);
      partial[j] += d * d;
    }
  }
  double total = 0.0;
  for (; i < n; ++i) {
    const double d = static_cast<double>(a[i]) - static_cast<double>(b[i]);
    total += d * d;
  }
  for (double p : partial)
    total += p;
  return total;
}

struct MetricName {
  Metric metric;
  const char* key;
  const char* label;
};

constexpr MetricName kMetricNames[] = {
    {Metric::kReconstructionError, "reconstruction_error", "Reconstruct. error"},
    {Metric::kLatentPredError, "latent_pred_error", "Latent pred. error"},
    {Metric::kLatentStd, "latent_std", "Latent std dev."},
    {Metric::kMahalanobis, "mahalanobis", "Mahalanobis"},
    {Metric::kPcaResidual, "pca_residual", "PCA residual (SPE)"},
    {Metric::kL2ToMean, "l2_to_mean", "Latent dist. (L2)"},
    {Metric::kCosineToMean, "cosine_to_mean", "Latent cosine dist."},
    {Metric::kTrainingLoss, "training_loss", "Training Loss"},
    {Metric::kLatentPredRatio, "latent_pred_ratio", "Latent pred. ratio"},
    {Metric::kKnnDistance, "knn_distance", "kNN distance"},
    {Metric::kClassHead, "class_head", "Class head"},
    {Metric::kReader, "reader", "Gauge reader"},
    {Metric::kReaderDirected, "reader_directed", "Gauge reader, directed"},
    {Metric::kFrameStats, "frame_stats", "Frame stats (baseline)"},
};

const MetricName& name_of(Metric metric) {
  return kMetricNames[static_cast<int>(metric)];
}

void check_not_nan(const std::vector<double>& scores) {
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (std::isnan(scores[i]))
      throw DataError("score of frame pair " + std::to_string(i) + " is NaN");
  }
}

}  // namespace

const std::vector<Metric>& all_metrics() {
  static const std::vector<Metric> metrics = [] {
    std::vector<Metric> out;
    for (const auto& m : kMetricNames)
      out.push_back(m.metric);
    return out;
  }();
  return metrics;
}

const std::vector<Metric>& default_metrics() {
  static const std::vector<Metric> metrics = [] {
    std::vector<Metric> out;
    for (Metric m : all_metrics()) {
      if (m != Metric::kClassHead && m != Metric::kReader && m != Metric::kReaderDirected)
        out.push_back(m);
    }
    return out;
  }();
  return metrics;
}

torch::Tensor class_head_score(const torch::Tensor& logit) {
  if (!logit.defined() || logit.dim() != 1) {
    throw DataError("class_head_score: expected logits [B], got " +
                    (logit.defined() ? c10::str(logit.sizes()) : std::string("none")));
  }
  return torch::nn::functional::softplus(-logit.to(torch::kFloat64));
}

std::vector<double> reader_scores(const torch::Tensor& frames, bool weigh_by_rim) {
  if (!frames.defined() || frames.dim() != 4 || frames.size(1) != 3 ||
      frames.scalar_type() != torch::kUInt8) {
    throw DataError("reader_scores: expected uint8 frames [B,3,H,W], got " +
                    (frames.defined() ? c10::str(frames.sizes()) + " " +
                                            std::string(c10::toString(frames.scalar_type()))
                                      : std::string("none")));
  }
  // The 8-bit BGR frames OpenCV reads them as (headers over the tensor's bytes).
  const torch::Tensor bgr = frames.to(torch::kCPU).flip(1).permute({0, 2, 3, 1}).contiguous();
  std::vector<cv::Mat> views;
  for (std::int64_t i = 0; i < bgr.size(0); ++i) {
    views.emplace_back(static_cast<int>(bgr.size(1)), static_cast<int>(bgr.size(2)), CV_8UC3,
                       bgr[i].data_ptr<std::uint8_t>());
  }
  return reader_scores(views, weigh_by_rim);
}

std::vector<double> reader_scores(const std::vector<cv::Mat>& bgr_frames, bool weigh_by_rim) {
  for (std::size_t i = 0; i < bgr_frames.size(); ++i) {
    if (bgr_frames[i].type() != CV_8UC3) {
      throw DataError("reader_scores: frame " + std::to_string(i) +
                      " is not 8-bit BGR (OpenCV type " + std::to_string(bgr_frames[i].type()) +
                      ")");
    }
  }
  std::vector<double> out(bgr_frames.size());
  at::parallel_for(0, static_cast<std::int64_t>(bgr_frames.size()), 1,
                   [&](std::int64_t begin, std::int64_t end) {
                     for (std::int64_t i = begin; i < end; ++i) {
                       const auto k = static_cast<std::size_t>(i);
                       const reading::GaugeReading r =
                           reading::read_gauge(bgr_frames[k], std::nullopt);
                       const double rim = weigh_by_rim ? r.rim_support.value_or(1.0) : 1.0;
                       out[k] = 1.0 - (r.readable ? r.confidence * rim : 0.0);
                     }
                   });
  return out;
}

std::vector<double> windowed_reader_scores(const std::vector<double>& per_frame,
                                           std::int64_t window) {
  if (per_frame.size() < 2 || window < 1) {
    throw DataError("windowed_reader_scores: need >= 2 frames and a window >= 1, got " +
                    std::to_string(per_frame.size()) + " frames, window " + std::to_string(window));
  }
  std::vector<double> out;
  for (std::size_t t = 0; t + 1 < per_frame.size(); ++t) {
    const std::size_t last = t + 1;
    const std::size_t first = last + 1 >= static_cast<std::size_t>(window)
                                  ? last + 1 - static_cast<std::size_t>(window)
                                  : 0;
    double sum = 0.0;
    for (std::size_t i = first; i <= last; ++i)
      sum += per_frame[i];
    out.push_back(sum / static_cast<double>(last - first + 1));
  }
  return out;
}

const char* metric_key(Metric metric) {
  return name_of(metric).key;
}
const char* metric_label(Metric metric) {
  return name_of(metric).label;
}

std::optional<Metric> parse_metric(const std::string& key) {
  for (const auto& m : kMetricNames) {
    if (key == m.key) return m.metric;
  }
  return std::nullopt;
}

std::string metric_label(const std::string& key) {
  const auto metric = parse_metric(key);
  return metric ? metric_label(*metric) : key;
}

int metric_order(const std::string& key) {
  const auto metric = parse_metric(key);
  return metric ? static_cast<int>(*metric) : static_cast<int>(std::size(kMetricNames));
}

torch::Tensor mean_squared_error(const torch::Tensor& predicted, const torch::Tensor& target) {
  if (!predicted.defined() || !target.defined() || predicted.sizes() != target.sizes() ||
      predicted.dim() < 1) {
    throw DataError("mean_squared_error: expected two tensors [B,...] of equal shape, got " +
                    (predicted.defined() ? c10::str(predicted.sizes()) : std::string("none")) +
                    " and " + (target.defined() ? c10::str(target.sizes()) : std::string("none")));
  }
  if (predicted.scalar_type() != torch::kFloat32 || target.scalar_type() != torch::kFloat32 ||
      !predicted.device().is_cpu() || !target.device().is_cpu()) {
    const torch::Tensor diff = predicted.to(torch::kFloat64) - target.to(torch::kFloat64);
    return diff.square().reshape({diff.size(0), -1}).mean(1);
  }
  // float32 on the CPU (every score): one pass per sample, accumulated in double, instead of two
  // conversions and three element-wise ops on float64 copies.
  const torch::Tensor a = predicted.contiguous();
  const torch::Tensor b = target.contiguous();
  const std::int64_t batch = a.size(0);
  const std::int64_t n = batch == 0 ? 0 : a.numel() / batch;
  torch::Tensor out = torch::empty({batch}, torch::kFloat64);
  const float* pa = a.data_ptr<float>();
  const float* pb = b.data_ptr<float>();
  double* po = out.data_ptr<double>();
  at::parallel_for(0, batch, 1, [&](std::int64_t begin, std::int64_t end) {
    for (std::int64_t s = begin; s < end; ++s)
      po[s] = n == 0
                  ? std::numeric_limits<double>::quiet_NaN()
                  : sum_of_squared_differences(pa + s * n, pb + s * n, n) / static_cast<double>(n);
  });
  return out;
}

torch::Tensor reference_corrected_error(const torch::Tensor& predicted,
                                        const torch::Tensor& reference,
                                        const torch::Tensor& target) {
  return (mean_squared_error(predicted, target) + kReferenceEpsilon).log() -
         (mean_squared_error(reference, target) + kReferenceEpsilon).log();
}

std::vector<double> running_max(const std::vector<double>& pair_scores) {
  check_not_nan(pair_scores);
  std::vector<double> out(pair_scores.size());
  double best = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pair_scores.size(); ++i)
    out[i] = best = std::max(best, pair_scores[i]);
  return out;
}

double trajectory_score(const std::vector<double>& pair_scores) {
  if (pair_scores.empty()) throw DataError("trajectory score of a video without frame pairs");
  check_not_nan(pair_scores);
  return *std::max_element(pair_scores.begin(), pair_scores.end());
}

double trajectory_minimum(const std::vector<double>& pair_scores) {
  if (pair_scores.empty()) throw DataError("trajectory minimum of a video without frame pairs");
  check_not_nan(pair_scores);
  return *std::min_element(pair_scores.begin(), pair_scores.end());
}

}  // namespace wmfc

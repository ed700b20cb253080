#include "calibration/frame_stats.h"

#include <torch/torch.h>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace wmfc {

namespace {

constexpr int kClippedLevel = 250;
constexpr int kDarkLevel = 5;

double share_of(const cv::Mat& mask) {
  return static_cast<double>(cv::countNonZero(mask)) / static_cast<double>(mask.total());
}

}  // namespace

std::array<double, kFrameStatsDims> FrameStats::values() const {
  return {brightness,     contrast,         sharpness,    saturation_mean,
          saturation_std, clipped_fraction, dark_fraction};
}

const std::vector<std::string>& frame_stats_names() {
  static const std::vector<std::string> names = {
      "brightness",     "contrast",         "sharpness",    "saturation_mean",
      "saturation_std", "clipped_fraction", "dark_fraction"};
  return names;
}

FrameStats frame_stats(const cv::Mat& frame) {
  if (frame.empty() || frame.type() != CV_8UC3) {
    throw DataError("frame_stats: expected a non-empty 8-bit BGR frame (CV_8UC3), got " +
                    (frame.empty()
                         ? std::string("an empty frame")
                         : "type " + std::to_string(frame.type()) + " of " +
                               std::to_string(frame.cols) + "x" + std::to_string(frame.rows)));
  }
  FrameStats out;
  cv::Mat grey, hsv, laplacian, channel_max;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(frame, hsv, cv::COLOR_BGR2HSV);

  cv::Scalar mean, stddev;
  cv::meanStdDev(grey, mean, stddev);  // population std (divides by the pixel count)
  out.brightness = mean[0] / 255.0;
  out.contrast = stddev[0] / 255.0;

  // Variance of the Laplacian: the standard focus measure (Pech-Pacheco et al., ICPR 2000); the
  // log keeps blur and sharp texture on one scale for the Mahalanobis distance.
  cv::Laplacian(grey, laplacian, CV_64F, 1);
  cv::meanStdDev(laplacian, mean, stddev);
  out.sharpness = std::log1p(stddev[0] * stddev[0]);

  cv::Mat saturation;
  cv::extractChannel(hsv, saturation, 1);
  cv::meanStdDev(saturation, mean, stddev);
  out.saturation_mean = mean[0] / 255.0;
  out.saturation_std = stddev[0] / 255.0;

  cv::Mat value;
  cv::extractChannel(hsv, value, 2);  // V = max(B,G,R)
  out.clipped_fraction = share_of(value >= kClippedLevel);
  out.dark_fraction = share_of(grey <= kDarkLevel);
  return out;
}

torch::Tensor frame_stats_features(const std::vector<cv::Mat>& frames) {
  torch::Tensor out = torch::empty({static_cast<std::int64_t>(frames.size()), kFrameStatsDims},
                                   torch::TensorOptions().dtype(torch::kFloat64));
  auto rows = out.accessor<double, 2>();
  for (std::size_t t = 0; t < frames.size(); ++t) {
    const auto values = frame_stats(frames[t]).values();
    for (int j = 0; j < kFrameStatsDims; ++j)
      rows[static_cast<std::int64_t>(t)][j] = values[j];
  }
  return out;
}

std::vector<double> frame_stats_scores(const torch::Tensor& features,
                                       const LatentStatistics& stats) {
  if (!features.defined() || features.dim() != 2 || features.size(0) < 2) {
    throw DataError("frame_stats_scores: expected features [T,7] with T >= 2 frames");
  }
  const torch::Tensor d2 = stats.mahalanobis(features.slice(0, 1)).contiguous();
  return std::vector<double>(d2.data_ptr<double>(), d2.data_ptr<double>() + d2.numel());
}

}  // namespace wmfc

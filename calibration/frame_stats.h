// The frame-statistics baseline (`frame_stats` metric): simple image statistics per frame and
// their Mahalanobis distance to the statistics of the training split — no world model — so a
// report shows what the world model adds. OOD conditions in the data (shadows, glare, blur, poor
// lighting) move exactly these statistics, which makes the baseline a fair one.
#pragma once

#include <torch/types.h>

#include <opencv2/core.hpp>

#include <array>
#include <string>
#include <vector>

#include "calibration/statistics.h"

namespace wmfc {

constexpr int kFrameStatsDims = 7;

// Features of one frame, each in [0,1] except sharpness.
struct FrameStats {
  double brightness = 0;        // mean grey level / 255
  double contrast = 0;          // population std of the grey level / 255
  double sharpness = 0;         // log(1 + variance of the 3x3 Laplacian of the grey image, in DN²)
  double saturation_mean = 0;   // mean HSV saturation / 255
  double saturation_std = 0;    // population std of HSV saturation / 255
  double clipped_fraction = 0;  // share of pixels with max(B,G,R) >= 250 (glare, blown highlights)
  double dark_fraction = 0;     // share of pixels with grey level <= 5 (crushed shadows)

  std::array<double, kFrameStatsDims> values() const;
};

// Feature names in `values()` order, for reports and bands.json.
const std::vector<std::string>& frame_stats_names();

// frame: 8-bit BGR (CV_8UC3), non-empty; DataError naming the type/size otherwise.
FrameStats frame_stats(const cv::Mat& frame);
// frames → [T,7] float64 features (rows = frames).
torch::Tensor frame_stats_features(const std::vector<cv::Mat>& frames);

// Per frame pair t: Mahalanobis of frame t+1's features to `stats` (fitted on the training
// split's frame features with LatentStatsOptions{pca_dims = 0}).
// features [T,7] (frame_stats_features of one video) → T−1 scores.
std::vector<double> frame_stats_scores(const torch::Tensor& features,
                                       const LatentStatistics& stats);

}  // namespace wmfc

#include "calibration/frame_stats.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "tests/calibration/test_helpers.h"

using wmfc::frame_stats;
using wmfc::testing::error_of;

namespace {

// A textured frame: random 8-bit noise of the given mean level, seeded.
cv::Mat textured(int level, int seed) {
  cv::Mat frame(36, 64, CV_8UC3);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(frame, cv::RNG::NORMAL, cv::Scalar::all(level), cv::Scalar::all(30));
  return frame;
}

}  // namespace

TEST(FrameStats, UniformGreyFrame) {
  const auto s = frame_stats(cv::Mat(36, 64, CV_8UC3, cv::Scalar(128, 128, 128)));
  EXPECT_DOUBLE_EQ(s.brightness, 128.0 / 255.0);
  EXPECT_DOUBLE_EQ(s.contrast, 0.0);
  EXPECT_DOUBLE_EQ(s.sharpness, 0.0);
  EXPECT_DOUBLE_EQ(s.saturation_mean, 0.0);
  EXPECT_DOUBLE_EQ(s.saturation_std, 0.0);
  EXPECT_DOUBLE_EQ(s.clipped_fraction, 0.0);
  EXPECT_DOUBLE_EQ(s.dark_fraction, 0.0);
}

TEST(FrameStats, HalfBlackHalfWhite) {
  cv::Mat frame(36, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  frame(cv::Rect(32, 0, 32, 36)).setTo(cv::Scalar(255, 255, 255));
  const auto s = frame_stats(frame);
  EXPECT_DOUBLE_EQ(s.brightness, 0.5);
  EXPECT_DOUBLE_EQ(s.contrast, 0.5);  // population std of {0, 255} = 127.5
  EXPECT_DOUBLE_EQ(s.clipped_fraction, 0.5);
  EXPECT_DOUBLE_EQ(s.dark_fraction, 0.5);
  EXPECT_DOUBLE_EQ(s.saturation_mean, 0.0);
  EXPECT_GT(s.sharpness, 0.0);  // the edge
}

TEST(FrameStats, PureRedFrame) {
  const auto s = frame_stats(cv::Mat(10, 10, CV_8UC3, cv::Scalar(0, 0, 255)));  // BGR
  EXPECT_DOUBLE_EQ(s.saturation_mean, 1.0);
  EXPECT_DOUBLE_EQ(s.saturation_std, 0.0);
  EXPECT_DOUBLE_EQ(s.clipped_fraction, 1.0);     // V = max(B,G,R) = 255
  EXPECT_DOUBLE_EQ(s.brightness, 76.0 / 255.0);  // grey = round(0.299 * 255)
}

TEST(FrameStats, BlurLowersSharpness) {
  const cv::Mat sharp = textured(120, 1);
  cv::Mat blurred;
  cv::GaussianBlur(sharp, blurred, cv::Size(9, 9), 3.0);
  EXPECT_GT(frame_stats(sharp).sharpness, frame_stats(blurred).sharpness + 2.0);
}

TEST(FrameStats, RejectsWrongFrames) {
  EXPECT_EQ(error_of([] { frame_stats(cv::Mat()); }),
            "frame_stats: expected a non-empty 8-bit BGR frame (CV_8UC3), got an empty frame");
  EXPECT_EQ(error_of([] { frame_stats(cv::Mat(4, 6, CV_8UC1, cv::Scalar(0))); }),
            "frame_stats: expected a non-empty 8-bit BGR frame (CV_8UC3), got type 0 of 6x4");
}

// The baseline score: Mahalanobis of frame t+1's statistics to the training frames' statistics.
TEST(FrameStats, ScoresFlagAbnormalFrames) {
  std::vector<cv::Mat> train;
  for (int i = 0; i < 40; ++i)
    train.push_back(textured(110 + (i % 5) * 5, 100 + i));
  const torch::Tensor features = wmfc::frame_stats_features(train);
  ASSERT_EQ(features.sizes(), (std::vector<std::int64_t>{40, wmfc::kFrameStatsDims}));
  const auto stats = wmfc::LatentStatistics::fit(features, wmfc::LatentStatsOptions{0});

  std::vector<cv::Mat> video = {textured(115, 500), textured(120, 501), textured(20, 502)};
  const auto scores =
      wmfc::frame_stats_scores(wmfc::frame_stats_features(video), stats);  // pairs (0,1), (1,2)
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_GT(scores[1], 10.0 * scores[0]);  // the dark frame 2 is far from the training frames
  const torch::Tensor direct = stats.mahalanobis(wmfc::frame_stats_features({video[1]}));
  EXPECT_DOUBLE_EQ(scores[0], direct.item<double>());
  EXPECT_EQ(wmfc::frame_stats_names().size(), static_cast<std::size_t>(wmfc::kFrameStatsDims));
}

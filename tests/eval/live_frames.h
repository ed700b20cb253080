// Seeded frames of a moving inspection for the live-classifier tests (tests/eval, tests/cli).
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <vector>

namespace wmfc::test {

// A white bar moving right over uniform noise; a size other than the model's exercises the resize.
inline std::vector<cv::Mat> moving_bar_frames(int n, int width = 96, int height = 48) {
  cv::RNG rng(3);
  std::vector<cv::Mat> out;
  for (int t = 0; t < n; ++t) {
    cv::Mat f(height, width, CV_8UC3);
    rng.fill(f, cv::RNG::UNIFORM, 0, 255);
    cv::rectangle(f, cv::Rect(7 * t % width, 0, 16, height), cv::Scalar(255, 255, 255), -1);
    out.push_back(f);
  }
  return out;
}

}  // namespace wmfc::test

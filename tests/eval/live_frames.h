// Seeded frames of a moving inspection for the live-classifier tests (tests/eval, tests/cli), and
// a drawn gauge the reader can read (tests/calibration, tests/eval).
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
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

// A 128x96 BGR frame with a round gauge (grey bezel, white face, 270° of ticks, a dark needle
// at `needle_deg`), or an empty grey wall when `needle_deg` < 0.
inline cv::Mat gauge_frame(double needle_deg) {
  cv::Mat img(96, 128, CV_8UC3, cv::Scalar(70, 80, 90));
  if (needle_deg < 0) return img;
  const cv::Point c(64, 48);
  const auto at = [&](double deg, double r) {
    return cv::Point(cvRound(c.x + r * std::cos(deg * M_PI / 180)),
                     cvRound(c.y + r * std::sin(deg * M_PI / 180)));
  };
  cv::circle(img, c, 40, cv::Scalar(190, 190, 190), cv::FILLED, cv::LINE_AA);
  cv::circle(img, c, 36, cv::Scalar(245, 245, 245), cv::FILLED, cv::LINE_AA);
  for (int i = 0; i <= 10; ++i)
    cv::line(img, at(135 + 27.0 * i, 33), at(135 + 27.0 * i, 28), cv::Scalar(25, 25, 25), 1);
  cv::line(img, at(needle_deg + 180, 5), at(needle_deg, 30), cv::Scalar(20, 20, 22), 2,
           cv::LINE_AA);
  cv::circle(img, c, 3, cv::Scalar(20, 20, 22), cv::FILLED, cv::LINE_AA);
  return img;
}

}  // namespace wmfc::test

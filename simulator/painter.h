// Drawing in world units (mm on the scene plane) onto a raster layer with a given resolution,
// so the same scene description can be painted at several resolutions (a coarse background
// layer and a fine layer around the gauge) and line up exactly.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace wmfc::synth {

class Painter {
 public:
  // `image` is BGR 8-bit; its pixel (0,0) shows world point `origin`; `px_per_unit` pixels per
  // world unit.
  Painter(cv::Mat image, cv::Point2d origin, double px_per_unit);

  cv::Point2d to_px(const cv::Point2d& world) const;
  double to_px(double length) const { return length * px_per_unit_; }
  cv::Point2d to_world(const cv::Point2d& px) const;
  cv::Rect2d world_bounds() const;
  bool touches(const cv::Rect2d& world) const;  // the rectangle overlaps the layer
  double px_per_unit() const { return px_per_unit_; }
  const cv::Point2d& origin() const { return origin_; }
  cv::Mat& image() { return image_; }

  void polygon(const std::vector<cv::Point2d>& points, const cv::Scalar& colour);
  void polyline(const std::vector<cv::Point2d>& points, bool closed, const cv::Scalar& colour,
                double width);
  void line(const cv::Point2d& a, const cv::Point2d& b, const cv::Scalar& colour, double width);
  void disc(const cv::Point2d& centre, double radius, const cv::Scalar& colour);
  void rect(const cv::Rect2d& r, const cv::Scalar& colour);
  // Text of cap height `height` centred on `centre`, rotated by `angle` (rad) when non-zero.
  void text(const std::string& text, const cv::Point2d& centre, double height,
            const cv::Scalar& colour, double weight = 0.1, int font = 0, double angle = 0.0);
  // Calls shade(world point) for every pixel of `box` whose world point passes `inside`; the
  // returned BGR colour (0..255, alpha in [3] as 0..1) is blended in. For gradients.
  void shade(const cv::Rect2d& box,
             const std::function<bool(const cv::Point2d&, cv::Scalar* colour)>& shade_px);
  // Like `shade` for colours that vary along one axis only: `along_y` true → one colour per
  // row (shade_line gets the row's world y), else one per column. Much faster for long bands.
  void shade_lines(const cv::Rect2d& box, bool along_y,
                   const std::function<bool(double, cv::Scalar* colour)>& shade_line);

 private:
  cv::Mat image_;
  cv::Point2d origin_;
  double px_per_unit_;
};

// Smooth value noise anchored to world coordinates: lattice values from a hash of (seed, i, j)
// on a grid of `cell` world units, bicubically interpolated. Returns a CV_32F map of the
// painter's size with values in about [-1, 1]. Identical world points get identical values in
// every layer.
cv::Mat world_noise(const Painter& painter, double cell, std::uint64_t seed);

// Scales a BGR colour (clamped to 0..255).
cv::Scalar scale_colour(const cv::Scalar& c, double f);

}  // namespace wmfc::synth

// The dial of a gauge in an image: its outline as an ellipse (a circle seen at an angle) and a
// detector that finds the most prominent one.
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <vector>

namespace wmfc::reading {

// An ellipse in some plane (image pixels, or a scene plane): centre, semi-axes and the rotation
// of the x semi-axis (rad, image convention: from +x toward +y).
struct Ellipse {
  cv::Point2d center{0, 0};
  double rx = 1.0;
  double ry = 1.0;
  double angle = 0.0;  // rad

  cv::Point2d at(double theta, double scale = 1.0) const;  // boundary point at parameter theta
  std::vector<cv::Point2d> outline(int n, double scale = 1.0) const;
  bool contains(const cv::Point2d& p, double scale = 1.0) const;
  double major() const { return rx > ry ? rx : ry; }
  double minor() const { return rx > ry ? ry : rx; }
  // The symmetric linear map that takes the unit circle onto this ellipse (centre aside):
  // R(angle) diag(rx, ry) R(angle)^T. Its inverse "rectifies" the dial to a circle with the
  // least rotation, which is how the reader measures angles.
  cv::Matx22d circle_to_outline() const;
};

// A dial found in an image: its outline, and how much of its rim shows.
struct FoundDial {
  Ellipse outline;
  // [0, 1]: the share of 180 points spread over `outline` at which the bezel's radial edge shows
  // (within the last refit's tolerance along the radius). An occluder over the bezel, or a rim
  // lost in glare or darkness, hides it; a clean dial shows it almost all round.
  double rim_support = 0.0;
};

// Finds the most prominent dial in a BGR (or grey) image: cv::HoughCircles on a half-size
// median-blurred grey image, then an ellipse fitted (cv::fitEllipse, trimmed refits) to the
// strongest radial edge on 180 rays around the circle. nullopt when no circle is found.
std::optional<FoundDial> locate_dial(const cv::Mat& image);
// locate_dial's outline.
std::optional<Ellipse> find_dial(const cv::Mat& image);

}  // namespace wmfc::reading

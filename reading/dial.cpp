#include "reading/dial.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/image.h"

namespace wmfc::reading {

namespace {

// A radial gradient (Sobel of the σ = 2 px blurred grey) weaker than this is texture, not the
// bezel.
constexpr double kMinRimEdge = 40.0;

// Distance of a point from an ellipse's outline, measured along its radius (pixels).
double outline_residual(const cv::RotatedRect& e, const cv::Point2f& p) {
  const double a = e.angle * M_PI / 180.0, ca = std::cos(a), sa = std::sin(a);
  const double dx = p.x - e.center.x, dy = p.y - e.center.y;
  const double x = (ca * dx + sa * dy) / (0.5 * e.size.width);
  const double y = (-sa * dx + ca * dy) / (0.5 * e.size.height);
  return std::abs(std::sqrt(x * x + y * y) - 1.0) * 0.25 * (e.size.width + e.size.height);
}

// The share of `n` points spread over `outline` at which a radial edge of at least
// kMinRimEdge shows within `within` pixels along the radius (gx, gy: Sobel of the blurred grey).
double rim_support(const cv::Mat& gx, const cv::Mat& gy, const Ellipse& outline, double within,
                   int n) {
  int shown = 0;
  for (const cv::Point2d& p : outline.outline(n)) {
    const cv::Point2d ray = p - outline.center;
    const double length = std::hypot(ray.x, ray.y);
    if (!(length > 0)) continue;
    const cv::Point2d dir = ray / length;
    for (double d = -within; d <= within; d += 1.0) {
      const int x = cvRound(p.x + d * dir.x), y = cvRound(p.y + d * dir.y);
      if (x < 1 || y < 1 || x >= gx.cols - 1 || y >= gx.rows - 1) continue;
      if (std::abs(gx.at<float>(y, x) * dir.x + gy.at<float>(y, x) * dir.y) >= kMinRimEdge) {
        ++shown;
        break;
      }
    }
  }
  return static_cast<double>(shown) / n;
}

}  // namespace

cv::Point2d Ellipse::at(double theta, double scale) const {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double x = scale * rx * std::cos(theta), y = scale * ry * std::sin(theta);
  return {center.x + ca * x - sa * y, center.y + sa * x + ca * y};
}

std::vector<cv::Point2d> Ellipse::outline(int n, double scale) const {
  std::vector<cv::Point2d> out(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    out[static_cast<std::size_t>(i)] = at(2.0 * M_PI * i / n, scale);
  return out;
}

bool Ellipse::contains(const cv::Point2d& p, double scale) const {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double dx = p.x - center.x, dy = p.y - center.y;
  const double x = (ca * dx + sa * dy) / (scale * rx), y = (-sa * dx + ca * dy) / (scale * ry);
  return x * x + y * y <= 1.0;
}

cv::Matx22d Ellipse::circle_to_outline() const {
  const double c = std::cos(angle), s = std::sin(angle);
  const cv::Matx22d r(c, -s, s, c);
  return r * cv::Matx22d(rx, 0, 0, ry) * r.t();
}

std::optional<FoundDial> locate_dial(const cv::Mat& image) {
  // Halved below, a smaller image would be empty for OpenCV's resize (a 1x1 frame).
  if (image.cols < kMinFrameSide || image.rows < kMinFrameSide) return std::nullopt;
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  constexpr double kScale = 0.5;
  cv::Mat small;
  cv::resize(grey, small, cv::Size(), kScale, kScale, cv::INTER_AREA);
  cv::medianBlur(small, small, 5);
  std::vector<cv::Vec3f> circles;
  const int short_side = std::min(small.rows, small.cols);
  cv::HoughCircles(small, circles, cv::HOUGH_GRADIENT, 1.5, short_side / 4.0, 120, 60,
                   short_side / 10, static_cast<int>(short_side * 0.6));
  if (circles.empty()) return std::nullopt;
  const double cx = circles[0][0] / kScale, cy = circles[0][1] / kScale, r = circles[0][2] / kScale;

  // Refine to an ellipse: on each ray the strongest radial gradient near the circle.
  cv::Mat blurred, gx, gy;
  cv::GaussianBlur(grey, blurred, cv::Size(0, 0), 2.0);
  cv::Sobel(blurred, gx, CV_32F, 1, 0);
  cv::Sobel(blurred, gy, CV_32F, 0, 1);
  constexpr int kRays = 180;
  std::vector<cv::Point2f> points;
  for (int k = 0; k < kRays; ++k) {
    const double theta = 2.0 * M_PI * k / kRays, dx = std::cos(theta), dy = std::sin(theta);
    double best = kMinRimEdge;
    cv::Point2f best_point(-1, -1);
    for (double rr = 0.8 * r; rr <= 1.25 * r; rr += 1.0) {
      const int x = cvRound(cx + rr * dx), y = cvRound(cy + rr * dy);
      if (x < 1 || y < 1 || x >= grey.cols - 1 || y >= grey.rows - 1) continue;
      const double m = std::abs(gx.at<float>(y, x) * dx + gy.at<float>(y, x) * dy);
      if (m > best) {
        best = m;
        best_point = cv::Point2f(static_cast<float>(x), static_cast<float>(y));
      }
    }
    if (best_point.x >= 0) points.push_back(best_point);
  }
  auto tolerance = [r](int iteration) { return std::max(3.0, 0.04 * r * (3.0 - 0.5 * iteration)); };
  FoundDial out;
  int last_iteration = 0;
  if (points.size() < 20) {  // too few edges to fit an ellipse: the circle itself
    out.outline.center = {cx, cy};
    out.outline.rx = out.outline.ry = r;
  } else {
    cv::RotatedRect fit = cv::fitEllipse(points);
    for (int iteration = 0; iteration < 4; ++iteration) {
      std::vector<cv::Point2f> kept;
      for (const auto& p : points) {
        if (outline_residual(fit, p) < tolerance(iteration)) kept.push_back(p);
      }
      if (kept.size() < 20) break;
      points = kept;
      fit = cv::fitEllipse(points);
      last_iteration = iteration;
    }
    out.outline.center = {fit.center.x, fit.center.y};
    out.outline.rx = 0.5 * fit.size.width;
    out.outline.ry = 0.5 * fit.size.height;
    out.outline.angle = fit.angle * M_PI / 180.0;
  }
  out.rim_support = rim_support(gx, gy, out.outline, tolerance(last_iteration), kRays);
  return out;
}

std::optional<Ellipse> find_dial(const cv::Mat& image) {
  const auto found = locate_dial(image);
  if (!found) return std::nullopt;
  return found->outline;
}

}  // namespace wmfc::reading

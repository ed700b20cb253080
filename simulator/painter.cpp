#include "simulator/painter.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "simulator/random.h"

namespace wmfc::synth {

namespace {
constexpr int kShift = 4;  // sub-pixel bits for OpenCV's drawing functions
constexpr double kOne = 1 << kShift;

cv::Point fixed(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x * kOne)), static_cast<int>(std::lround(p.y * kOne))};
}
}  // namespace

Painter::Painter(cv::Mat image, cv::Point2d origin, double px_per_unit)
    : image_(std::move(image)), origin_(origin), px_per_unit_(px_per_unit) {}

cv::Point2d Painter::to_px(const cv::Point2d& w) const {
  return {(w.x - origin_.x) * px_per_unit_, (w.y - origin_.y) * px_per_unit_};
}

cv::Point2d Painter::to_world(const cv::Point2d& px) const {
  return {origin_.x + px.x / px_per_unit_, origin_.y + px.y / px_per_unit_};
}

cv::Rect2d Painter::world_bounds() const {
  return {origin_.x, origin_.y, image_.cols / px_per_unit_, image_.rows / px_per_unit_};
}

bool Painter::touches(const cv::Rect2d& world) const {
  return (world & world_bounds()).area() > 0;
}

void Painter::polygon(const std::vector<cv::Point2d>& points, const cv::Scalar& colour) {
  if (points.size() < 3) return;
  std::vector<cv::Point> px;
  px.reserve(points.size());
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& p : points) {
    const cv::Point2d q = to_px(p);
    x0 = std::min(x0, q.x), y0 = std::min(y0, q.y), x1 = std::max(x1, q.x), y1 = std::max(y1, q.y);
    px.push_back(fixed(q));
  }
  if (x1 < -2 || y1 < -2 || x0 > image_.cols + 2 || y0 > image_.rows + 2) return;
  const cv::Point* pts = px.data();
  const int n = static_cast<int>(px.size());
  cv::fillPoly(image_, &pts, &n, 1, colour, cv::LINE_AA, kShift);
}

void Painter::polyline(const std::vector<cv::Point2d>& points, bool closed,
                       const cv::Scalar& colour, double width) {
  for (std::size_t i = 0; i + 1 < points.size(); ++i)
    line(points[i], points[i + 1], colour, width);
  if (closed && points.size() > 2) line(points.back(), points.front(), colour, width);
}

void Painter::line(const cv::Point2d& a, const cv::Point2d& b, const cv::Scalar& colour,
                   double width) {
  // A line is a thin quadrilateral so sub-pixel widths keep their weight (fillPoly AA).
  const cv::Point2d d = b - a;
  const double len = std::hypot(d.x, d.y);
  if (len <= 0) return;
  const double w = std::max(width, 0.7 / px_per_unit_);  // at least ~0.7 px wide
  const cv::Point2d n(-d.y / len * 0.5 * w, d.x / len * 0.5 * w);
  polygon({a + n, b + n, b - n, a - n}, colour);
}

void Painter::disc(const cv::Point2d& centre, double radius, const cv::Scalar& colour) {
  const double r_px = to_px(radius);
  const int n = std::max(12, std::min(256, static_cast<int>(r_px * 1.5)));
  std::vector<cv::Point2d> pts(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double t = 2.0 * M_PI * i / n;
    pts[static_cast<std::size_t>(i)] = centre + radius * cv::Point2d(std::cos(t), std::sin(t));
  }
  polygon(pts, colour);
}

void Painter::rect(const cv::Rect2d& r, const cv::Scalar& colour) {
  polygon({r.tl(), {r.x + r.width, r.y}, r.br(), {r.x, r.y + r.height}}, colour);
}

void Painter::text(const std::string& text, const cv::Point2d& centre, double height,
                   const cv::Scalar& colour, double weight, int font, double angle) {
  const double h_px = to_px(height);
  if (h_px < 2.5 || text.empty()) return;  // unreadable at this resolution: leave it out
  int baseline = 0;
  const cv::Size unit = cv::getTextSize(text, font, 1.0, 1, &baseline);
  const double scale = h_px / std::max(1, unit.height);
  const int thickness = std::max(1, static_cast<int>(std::lround(weight * h_px)));
  const cv::Size size = cv::getTextSize(text, font, scale, thickness, &baseline);
  const cv::Point2d c = to_px(centre);
  if (std::abs(angle) < 1e-6) {
    const cv::Point org(static_cast<int>(std::lround(c.x - 0.5 * size.width)),
                        static_cast<int>(std::lround(c.y + 0.5 * size.height)));
    cv::putText(image_, text, org, font, scale, colour, thickness, cv::LINE_AA);
    return;
  }
  // Rotated text: draw into a patch with a mask and warp it in.
  const int pad = thickness + 2;
  cv::Mat patch(size.height + baseline + 2 * pad, size.width + 2 * pad, CV_8UC1, cv::Scalar(0));
  cv::putText(patch, text, cv::Point(pad, pad + size.height), font, scale, cv::Scalar(255),
              thickness, cv::LINE_AA);
  const cv::Point2d pc(0.5 * patch.cols, pad + 0.5 * size.height);
  cv::Mat m = cv::getRotationMatrix2D(pc, -angle * 180.0 / M_PI, 1.0);
  m.at<double>(0, 2) += c.x - pc.x;
  m.at<double>(1, 2) += c.y - pc.y;
  cv::Mat mask;
  cv::warpAffine(patch, mask, m, image_.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  const cv::Rect roi = cv::boundingRect(mask);
  if (roi.area() == 0) return;
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const uchar* a = mask.ptr<uchar>(y);
    cv::Vec3b* p = image_.ptr<cv::Vec3b>(y);
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      if (!a[x]) continue;
      const double t = a[x] / 255.0;
      for (int k = 0; k < 3; ++k) {
        p[x][k] = cv::saturate_cast<uchar>(p[x][k] * (1 - t) + colour[k] * t);
      }
    }
  }
}

void Painter::shade(const cv::Rect2d& box,
                    const std::function<bool(const cv::Point2d&, cv::Scalar*)>& shade_px) {
  const cv::Point2d a = to_px(box.tl()), b = to_px(box.br());
  const int x0 = std::max(0, static_cast<int>(std::floor(a.x)));
  const int y0 = std::max(0, static_cast<int>(std::floor(a.y)));
  const int x1 = std::min(image_.cols, static_cast<int>(std::ceil(b.x)) + 1);
  const int y1 = std::min(image_.rows, static_cast<int>(std::ceil(b.y)) + 1);
  cv::Scalar c;
  for (int y = y0; y < y1; ++y) {
    cv::Vec3b* p = image_.ptr<cv::Vec3b>(y);
    for (int x = x0; x < x1; ++x) {
      c[3] = 1.0;
      if (!shade_px(to_world({x + 0.5, y + 0.5}), &c)) continue;
      const double t = std::max(0.0, std::min(1.0, c[3]));
      for (int k = 0; k < 3; ++k) {
        p[x][k] = cv::saturate_cast<uchar>(p[x][k] * (1 - t) + c[k] * t);
      }
    }
  }
}

void Painter::shade_lines(const cv::Rect2d& box, bool along_y,
                          const std::function<bool(double, cv::Scalar*)>& shade_line) {
  const cv::Point2d a = to_px(box.tl()), b = to_px(box.br());
  const int x0 = std::max(0, static_cast<int>(std::floor(a.x)));
  const int y0 = std::max(0, static_cast<int>(std::floor(a.y)));
  const int x1 = std::min(image_.cols, static_cast<int>(std::ceil(b.x)) + 1);
  const int y1 = std::min(image_.rows, static_cast<int>(std::ceil(b.y)) + 1);
  if (x1 <= x0 || y1 <= y0) return;
  const int n = along_y ? y1 - y0 : x1 - x0;
  cv::Scalar c;
  for (int i = 0; i < n; ++i) {
    const int u = (along_y ? y0 : x0) + i;
    c[3] = 1.0;
    const cv::Point2d w = to_world({u + 0.5, u + 0.5});
    if (!shade_line(along_y ? w.y : w.x, &c)) continue;
    const double t = std::max(0.0, std::min(1.0, c[3]));
    cv::Mat line =
        along_y ? image_(cv::Rect(x0, u, x1 - x0, 1)) : image_(cv::Rect(u, y0, 1, y1 - y0));
    const cv::Scalar colour(c[0], c[1], c[2]);
    if (t >= 0.999) {
      line.setTo(colour);
    } else if (t > 0.001) {
      cv::addWeighted(line, 1.0 - t, cv::Mat(line.size(), line.type(), colour), t, 0, line);
    }
  }
}

cv::Mat world_noise(const Painter& painter, double cell, std::uint64_t seed) {
  const cv::Rect2d w = painter.world_bounds();
  const int i0 = static_cast<int>(std::floor(w.x / cell)) - 2;
  const int j0 = static_cast<int>(std::floor(w.y / cell)) - 2;
  const int ni = static_cast<int>(std::ceil(w.width / cell)) + 5;
  const int nj = static_cast<int>(std::ceil(w.height / cell)) + 5;
  cv::Mat lattice(nj, ni, CV_32F);
  for (int j = 0; j < nj; ++j) {
    for (int i = 0; i < ni; ++i) {
      const std::uint64_t h =
          mix_seed(seed, (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i0 + i)) << 32) |
                             static_cast<std::uint32_t>(j0 + j));
      lattice.at<float>(j, i) = static_cast<float>((h >> 11) * 0x1.0p-53 * 2.0 - 1.0);
    }
  }
  // Layer pixel (u, v) → lattice coordinate: (origin + (u + 0.5) / ppu) / cell - i0.
  const double s = 1.0 / (painter.px_per_unit() * cell);
  cv::Mat m = (cv::Mat_<double>(2, 3) << s, 0, (w.x + 0.5 / painter.px_per_unit()) / cell - i0, 0,
               s, (w.y + 0.5 / painter.px_per_unit()) / cell - j0);
  cv::Mat out;
  const cv::Mat& image = const_cast<Painter&>(painter).image();
  cv::warpAffine(lattice, out, m, image.size(), cv::INTER_CUBIC | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  return out;
}

cv::Scalar scale_colour(const cv::Scalar& c, double f) {
  return {std::min(255.0, std::max(0.0, c[0] * f)), std::min(255.0, std::max(0.0, c[1] * f)),
          std::min(255.0, std::max(0.0, c[2] * f)), c[3]};
}

}  // namespace wmfc::synth

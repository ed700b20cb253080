#include "simulator/perturbations.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "simulator/trajectory.h"

namespace wmfc::synth {

double ramp(double t, double t0, double duration) {
  if (duration <= 0) return t >= t0 ? 1.0 : 0.0;
  return ease((t - t0) / duration);
}

std::vector<cv::Point2d> Occluder::at(double t) const {
  const cv::Point2d shift = direction * (travel * ramp(t, t_in, t_move));
  std::vector<cv::Point2d> out(shape.size());
  double rot = 0;
  if (swing > 0)
    rot = swing * std::sin(2 * M_PI * swing_freq * t) *
          (0.3 + 0.7 * std::exp(-std::max(0.0, t - t_in - t_move)));
  cv::Point2d pivot = shape.empty() ? cv::Point2d() : shape.front();
  const double c = std::cos(rot), s = std::sin(rot);
  for (std::size_t i = 0; i < shape.size(); ++i) {
    const cv::Point2d d = shape[i] - pivot;
    out[i] = pivot + cv::Point2d(c * d.x - s * d.y, s * d.x + c * d.y) + shift;
  }
  return out;
}

std::vector<cv::Point2d> ShadowCaster::at(double t) const {
  const cv::Point2d shift = direction * (travel * ramp(t, t_in, t_move));
  std::vector<cv::Point2d> out(shape);
  for (auto& p : out)
    p += shift;
  return out;
}

double signed_distance(const std::vector<cv::Point2d>& poly, const cv::Point2d& p) {
  double best = 1e300;
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const cv::Point2d& a = poly[j];
    const cv::Point2d& b = poly[i];
    if ((b.y > p.y) != (a.y > p.y) && p.x < (a.x - b.x) * (p.y - b.y) / (a.y - b.y) + b.x) in = !in;
    const cv::Point2d ab = b - a, ap = p - a;
    const double len2 = ab.dot(ab);
    const double u = len2 > 0 ? std::max(0.0, std::min(1.0, ap.dot(ab) / len2)) : 0.0;
    const cv::Point2d q = a + u * ab - p;
    best = std::min(best, q.dot(q));
  }
  return (in ? 1.0 : -1.0) * std::sqrt(best);
}

namespace {

// Even-odd ray casting; the polygons here are simple.
bool inside_polygon(const std::vector<cv::Point2d>& poly, const cv::Point2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const cv::Point2d& a = poly[i];
    const cv::Point2d& b = poly[j];
    if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) in = !in;
  }
  return in;
}

}  // namespace

double share_inside(const std::vector<std::vector<cv::Point2d>>& polygons,
                    const std::vector<cv::Point2d>& points) {
  if (points.empty()) return 0;
  int n = 0;
  for (const auto& p : points) {
    for (const auto& poly : polygons) {
      if (inside_polygon(poly, p)) {
        ++n;
        break;
      }
    }
  }
  return static_cast<double>(n) / points.size();
}

double ShadowCaster::transmission(const std::vector<cv::Point2d>& now, const cv::Point2d& p) const {
  const double d = signed_distance(now, p);
  const double phi = 0.5 * (1.0 + std::erf(d / (std::sqrt(2.0) * softness)));
  return 1.0 - darkness * phi;
}

void Highlight::prepare() {
  ca_ = std::cos(angle), sa_ = std::sin(angle);
  cg_ = std::cos(glass.angle), sg_ = std::sin(glass.angle);
}

double Highlight::value(const cv::Point2d& p, double t, const cv::Point2d& aim_offset) const {
  const double lv = level(t);
  if (lv <= 0) return 0.0;
  const cv::Point2d c = glass.center + centre - parallax * aim_offset;
  const double ca = ca_, sa = sa_;
  const double dx = p.x - c.x, dy = p.y - c.y;
  const double u = (ca * dx + sa * dy) / a, v = (-sa * dx + ca * dy) / b;
  const double e = 0.5 * (u * u + v * v);
  if (e > 12) return 0.0;
  // Confined to the glass with a soft rim.
  const double cg = cg_, sg = sg_;
  const double gx = p.x - glass.center.x, gy = p.y - glass.center.y;
  const double qx = (cg * gx + sg * gy) / glass.rx, qy = (-sg * gx + cg * gy) / glass.ry;
  const double rr = std::sqrt(qx * qx + qy * qy);
  const double rim = rr < 0.9 ? 1.0 : std::max(0.0, (0.96 - rr) / 0.06);
  return lv * std::exp(-e) * rim;
}

double BlurModel::sigma_px(double t, int frame_height) const {
  if (kind == kNone) return 0.0;
  const double mod = 1.0 - hunt_amp * 0.5 * (1.0 + std::sin(2 * M_PI * hunt_freq * t));
  return sigma * frame_height * ramp(t, t_in, t_ramp) * mod;
}

void apply_blur(cv::Mat& image, BlurModel::Kind kind, double sigma_px, double angle) {
  if (sigma_px < 0.3 || kind == BlurModel::kNone) return;
  if (kind == BlurModel::kDefocus) {
    cv::GaussianBlur(image, image, cv::Size(0, 0), sigma_px);
    return;
  }
  // Motion: a line of length L = sqrt(12) sigma, anti-aliased, normalised.
  const double len = std::sqrt(12.0) * sigma_px;
  const int size = 2 * static_cast<int>(std::ceil(0.5 * len)) + 3;
  cv::Mat k(size, size, CV_32F, cv::Scalar(0));
  const cv::Point2d c(0.5 * (size - 1), 0.5 * (size - 1));
  const cv::Point2d d(0.5 * len * std::cos(angle), 0.5 * len * std::sin(angle));
  cv::line(k, cv::Point(cvRound((c.x - d.x) * 16), cvRound((c.y - d.y) * 16)),
           cv::Point(cvRound((c.x + d.x) * 16), cvRound((c.y + d.y) * 16)), cv::Scalar(1.0), 1,
           cv::LINE_AA, 4);
  const double s = cv::sum(k)[0];
  if (s <= 0) return;
  k /= s;
  cv::filter2D(image, image, -1, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
}

}  // namespace wmfc::synth

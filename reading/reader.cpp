#include "reading/reader.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace wmfc::reading {

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kAngles = 720;                    // 0.5° per sample
constexpr int kRings = 12;                      // radii 0.25 … 0.55 of the dial
constexpr double kInner = 0.25, kOuter = 0.55;  // inside the ticks, outside the hub
constexpr int kFaceHalfWindow = 40;             // ±20°: the local face of a ring
constexpr int kRivalGap = 20;                   // a rival peak is ≥ 10° from the needle
constexpr int kCentroidHalfWindow = 12;         // a needle's blob spans at most ±6° of a ring
constexpr int kAcross = 3;                      // pixels searched either side of a needle line
constexpr double kOutlierResidual = 0.004;  // a needle point this far off its line (of the radius)
constexpr double kTailShare = 0.3;          // a tail stands out at least this share of the pointer
constexpr int kTailHalfWindow = 50;         // and lies within ±25° of the pointer's opposite
constexpr double kMaxHubOffset = 0.15;  // hub estimates farther from the centre are not trusted  //
                                        // a tail stands out at least this share of the pointer
constexpr double kSnrForFullConfidence = 12.0;

double wrap360(double deg) {
  double a = std::fmod(deg, 360.0);
  return a < 0 ? a + 360.0 : a;
}

int wrap_index(int i) {
  return ((i % kAngles) + kAngles) % kAngles;
}

int circular_distance(int a, int b) {
  const int d = std::abs(a - b) % kAngles;
  return std::min(d, kAngles - d);
}

float bilinear(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  const int xa = std::max(0, std::min(x0, img.cols - 1)),
            ya = std::max(0, std::min(y0, img.rows - 1));
  const double fx = x - x0, fy = y - y0;
  const float* r0 = img.ptr<float>(ya);
  const float* r1 = img.ptr<float>(y1);
  return static_cast<float>((1 - fy) * ((1 - fx) * r0[xa] + fx * r0[x1]) +
                            fy * ((1 - fx) * r1[xa] + fx * r1[x1]));
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Robust standard deviation (1.4826 × median absolute deviation).
double robust_sigma(const std::vector<double>& v) {
  const double m = median_of(v);
  std::vector<double> dev(v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    dev[i] = std::abs(v[i] - m);
  return 1.4826 * median_of(std::move(dev));
}

// The best score at least kRivalGap from the needle's angle and from `also` (its tail, or -1).
double rival_of(const std::vector<double>& score, int needle, int also) {
  double rival = 0;
  for (int i = 0; i < kAngles; ++i) {
    if (circular_distance(i, needle) < kRivalGap) continue;
    if (also >= 0 && circular_distance(i, also) < kRivalGap) continue;
    rival = std::max(rival, score[static_cast<std::size_t>(i)]);
  }
  return rival;
}

bool outline_inside(const Ellipse& e, cv::Size size, double margin) {
  for (const auto& p : e.outline(96)) {
    if (p.x < margin || p.y < margin || p.x > size.width - 1 - margin ||
        p.y > size.height - 1 - margin)
      return false;
  }
  return true;
}

// Samples of a rectified dial: grey levels at (radius fraction, angle index).
class DialSampler {
 public:
  DialSampler(const cv::Mat& grey, const cv::Point2d& centre, const cv::Matx22d& to_image)
      : grey_(grey), c_(centre), m_(to_image) {}
  // Grey level at a point of the rectified dial (unit circle = the outline).
  double at(const cv::Point2d& q) const {
    const cv::Vec2d p = m_ * cv::Vec2d(q.x, q.y);
    return bilinear(grey_, c_.x + p[0], c_.y + p[1]);
  }
  // On the ring of radius r about `hub` (rectified coordinates), at angle index (0.5° steps).
  double at(const cv::Point2d& hub, double r, double index) const {
    const double a = index * 0.5 * kDeg;
    return at(hub + cv::Point2d(r * std::cos(a), r * std::sin(a)));
  }

 private:
  const cv::Mat& grey_;
  cv::Point2d c_;
  cv::Matx22d m_;
};

// A line through the needle's points (total least squares): a point on it and its direction.
struct NeedleLine {
  cv::Point2d point;
  cv::Point2d direction;  // unit
};

NeedleLine fit_line(const std::vector<cv::Point2d>& points) {
  NeedleLine line;
  for (const auto& p : points)
    line.point += p;
  line.point *= 1.0 / points.size();
  double sxx = 0, sxy = 0, syy = 0;
  for (const auto& p : points) {
    const cv::Point2d d = p - line.point;
    sxx += d.x * d.x;
    sxy += d.x * d.y;
    syy += d.y * d.y;
  }
  const double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);  // principal axis
  line.direction = {std::cos(theta), std::sin(theta)};
  return line;
}

// Where `line` crosses radius r on its `direction` side (|p + t·d| = r, t ≥ 0 side).
std::optional<cv::Point2d> point_on_line(const NeedleLine& line, const cv::Point2d& direction,
                                         double r) {
  const double b = line.point.dot(direction), c0 = line.point.dot(line.point);
  const double disc = b * b - (c0 - r * r);
  if (disc < 0) return std::nullopt;
  return line.point + (-b + std::sqrt(disc)) * direction;
}

// Colour of a (float, 1- or 3-channel) image at a point of the rectified dial, bilinear.
class ColourSampler {
 public:
  ColourSampler(const cv::Mat& image, const cv::Point2d& centre, const cv::Matx22d& to_image)
      : image_(image), c_(centre), m_(to_image) {}
  cv::Vec3d at(const cv::Point2d& q) const {
    const cv::Vec2d p = m_ * cv::Vec2d(q.x, q.y);
    const double x = std::max(0.0, std::min(c_.x + p[0], image_.cols - 1.001));
    const double y = std::max(0.0, std::min(c_.y + p[1], image_.rows - 1.001));
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const double fx = x - x0, fy = y - y0;
    cv::Vec3d out;
    const int n = image_.channels();
    for (int ch = 0; ch < std::min(n, 3); ++ch) {
      auto v = [&](int yy, int xx) {
        return static_cast<double>(image_.ptr<float>(yy)[xx * n + ch]);
      };
      out[ch] = (1 - fy) * ((1 - fx) * v(y0, x0) + fx * v(y0, x0 + 1)) +
                fy * ((1 - fx) * v(y0 + 1, x0) + fx * v(y0 + 1, x0 + 1));
    }
    if (n == 1) out[1] = out[2] = out[0];
    return out;
  }

 private:
  const cv::Mat& image_;
  cv::Point2d c_;
  cv::Matx22d m_;
};

// How far out one end of the needle reaches, followed along `line` in `direction`: the
// outermost radius (steps of 2 % of the dial, one miss forgiven) at which the frame still has
// the needle's own colour (taken on the line at 30-45 % of the dial) rather than the face's
// beside it. Colour, not brightness, so a black pointer is not continued by red marks. A pointer
// reaches the scale; a tail stops short of it.
double reach(const ColourSampler& colour, const NeedleLine& line, const cv::Point2d& direction,
             double pixel) {
  const cv::Point2d across(-direction.y, direction.x);
  const double beside = std::max(6 * pixel, 0.06);
  cv::Vec3d needle(0, 0, 0);
  int n = 0;
  for (double r = 0.30; r <= 0.45; r += 0.05) {
    if (const auto q = point_on_line(line, direction, r)) {
      needle += colour.at(*q);
      ++n;
    }
  }
  if (n == 0) return 0;
  needle *= 1.0 / n;
  double reached = 0;
  int misses = 0;
  for (double r = 0.30; r <= 0.95; r += 0.02) {
    const auto q = point_on_line(line, direction, r);
    if (!q) break;
    const cv::Vec3d face =
        0.5 * (colour.at(*q + beside * across) + colour.at(*q - beside * across));
    const double separation = cv::norm(needle - face);
    bool like = false;
    for (int k = -kAcross; k <= kAcross && !like; ++k)
      like = separation > 0 &&
             cv::norm(colour.at(*q + k * pixel * across) - needle) < 0.5 * separation;
    if (like) {
      reached = r;
      misses = 0;
    } else if (++misses > 1) {
      break;
    }
  }
  return reached;
}

// Rings of grey levels about `hub` (rectified coordinates) and, per angle, how much darker and
// brighter than the face the rays are: per ring the difference from the ring's median over
// ±20° (the local face, so shadows and coloured bands cancel), then the median over the rings
// (so text, ticks or a drag pointer covering part of a ray count little).
struct AngularProfile {
  std::array<std::vector<double>, kRings> diff;  // ring j, angle i: grey − local face
  std::vector<double> dark, bright;              // per angle
};

double ring_radius(int j) {
  return kInner + (kOuter - kInner) * j / (kRings - 1.0);
}

AngularProfile angular_profile(const DialSampler& sampler, const cv::Point2d& hub) {
  AngularProfile p;
  std::vector<double> ring(kAngles), window, column(kRings);
  window.reserve(2 * kFaceHalfWindow + 1);
  for (int j = 0; j < kRings; ++j) {
    for (int i = 0; i < kAngles; ++i)
      ring[static_cast<std::size_t>(i)] = sampler.at(hub, ring_radius(j), i);
    auto& dj = p.diff[static_cast<std::size_t>(j)];
    dj.resize(kAngles);
    // The face is the median of the ring over ±kFaceHalfWindow samples. The window slides one
    // sample a step, kept sorted: the sample that leaves is erased, the one that enters is
    // inserted in order, and the median is the middle element (the value std::nth_element gives,
    // without selecting again from scratch at each of the 720 angles).
    window.clear();
    for (int k = -kFaceHalfWindow; k <= kFaceHalfWindow; ++k)
      window.push_back(ring[static_cast<std::size_t>(wrap_index(k))]);
    std::sort(window.begin(), window.end());
    for (int i = 0; i < kAngles; ++i) {
      if (i > 0) {
        const double leaving = ring[static_cast<std::size_t>(wrap_index(i - 1 - kFaceHalfWindow))];
        window.erase(std::lower_bound(window.begin(), window.end(), leaving));
        const double entering = ring[static_cast<std::size_t>(wrap_index(i + kFaceHalfWindow))];
        window.insert(std::upper_bound(window.begin(), window.end(), entering), entering);
      }
      dj[static_cast<std::size_t>(i)] =
          ring[static_cast<std::size_t>(i)] - window[static_cast<std::size_t>(kFaceHalfWindow)];
    }
  }
  p.dark.resize(kAngles);
  p.bright.resize(kAngles);
  for (int i = 0; i < kAngles; ++i) {
    for (int j = 0; j < kRings; ++j)
      column[static_cast<std::size_t>(j)] =
          p.diff[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
    const double med = median_of(column);
    p.dark[static_cast<std::size_t>(i)] = -med;
    p.bright[static_cast<std::size_t>(i)] = med;
  }
  return p;
}

int argmax(const std::vector<double>& v, int from = 0, int to = kAngles) {
  int best = wrap_index(from);
  for (int i = from; i < to; ++i) {
    if (v[static_cast<std::size_t>(wrap_index(i))] > v[static_cast<std::size_t>(best)])
      best = wrap_index(i);
  }
  return best;
}

// Points on the needle near angle `around` (rectified coordinates): per ring where it stands
// out, the centroid of the needle's own blob: the ring's strongest contrast within ±2°, and the
// contiguous run around it above half of that (so a numeral or tick beside it does not pull).
std::vector<cv::Point2d> needle_points(const AngularProfile& p, const cv::Point2d& hub, int around,
                                       double polarity, double height) {
  std::vector<cv::Point2d> pts;
  for (int j = 0; j < kRings; ++j) {
    const auto& dj = p.diff[static_cast<std::size_t>(j)];
    auto value = [&](int i) { return polarity * dj[static_cast<std::size_t>(wrap_index(i))]; };
    int top = around;
    for (int k = -4; k <= 4; ++k) {
      if (value(around + k) > value(top)) top = around + k;
    }
    const double v = value(top);
    if (v < 0.5 * height) continue;
    int lo = top, hi = top;
    while (hi - lo < 2 * kCentroidHalfWindow && value(lo - 1) >= 0.5 * v)
      --lo;
    while (hi - lo < 2 * kCentroidHalfWindow && value(hi + 1) >= 0.5 * v)
      ++hi;
    double sw = 0, sx = 0;
    for (int i = lo; i <= hi; ++i) {
      const double w = value(i) - 0.5 * v;
      sw += w;
      sx += w * i;
    }
    const double a = (sw > 0 ? sx / sw : top) * 0.5 * kDeg;
    pts.push_back(hub + ring_radius(j) * cv::Point2d(std::cos(a), std::sin(a)));
  }
  return pts;
}

// The line through an end's points, directed away from the hub.
NeedleLine end_line(const std::vector<cv::Point2d>& points, const cv::Point2d& hub, int around) {
  NeedleLine line;
  if (points.size() < 2) {
    const double a = around * 0.5 * kDeg;
    line.point = hub;
    line.direction = {std::cos(a), std::sin(a)};
    return line;
  }
  line = fit_line(points);
  // Trimmed refits: a ring whose centroid a numeral or tick pulled off the line is dropped.
  std::vector<cv::Point2d> kept = points;
  for (int iteration = 0; iteration < 3 && kept.size() > 3; ++iteration) {
    const cv::Point2d normal(-line.direction.y, line.direction.x);
    auto residual = [&](const cv::Point2d& q) { return std::abs((q - line.point).dot(normal)); };
    const auto worst =
        std::max_element(kept.begin(), kept.end(),
                         [&](const auto& a, const auto& b) { return residual(a) < residual(b); });
    if (residual(*worst) < kOutlierResidual) break;
    kept.erase(worst);
    line = fit_line(kept);
  }
  if (line.direction.dot(line.point - hub) < 0) line.direction = -line.direction;
  return line;
}

}  // namespace

const char* to_string(Refusal r) {
  switch (r) {
    case Refusal::kNone:
      return "read";
    case Refusal::kNoDial:
      return "no dial found";
    case Refusal::kDialCut:
      return "dial not wholly in the frame";
    case Refusal::kDialTooSmall:
      return "dial too small";
    case Refusal::kTooOblique:
      return "dial seen too obliquely";
    case Refusal::kNoNeedle:
      return "no needle found";
    case Refusal::kOffScale:
      return "needle outside the scale";
  }
  return "?";
}

double angle_difference_deg(double a, double b) {
  const double d = wrap360(a - b);
  return d > 180.0 ? 360.0 - d : d;
}

double rectified_angle_deg(const Ellipse& outline, const cv::Point2d& pivot,
                           const cv::Point2d& point) {
  const cv::Matx22d inv = outline.circle_to_outline().inv();
  const cv::Vec2d v = inv * cv::Vec2d(point.x - pivot.x, point.y - pivot.y);
  return wrap360(std::atan2(v[1], v[0]) / kDeg);
}

GaugeReading read_gauge(const cv::Mat& frame, const std::optional<Ellipse>& dial,
                        const ReaderOptions& o, const std::optional<GaugeScale>& scale) {
  GaugeReading out;
  if (frame.empty()) return out;
  if (dial) {
    out.dial = *dial;
  } else {
    const auto found = locate_dial(frame);
    if (!found) return out;  // kNoDial
    out.dial = found->outline;
    out.rim_support = found->rim_support;
  }
  const Ellipse& d = out.dial;
  out.view_angle_deg = std::acos(std::min(1.0, d.minor() / d.major())) / kDeg;
  if (!outline_inside(d, frame.size(), o.edge_margin_px)) {
    out.refusal = Refusal::kDialCut;
    return out;
  }
  if (d.major() < o.min_radius_px) {
    out.refusal = Refusal::kDialTooSmall;
    return out;
  }
  if (out.view_angle_deg > o.max_view_angle_deg) {
    out.refusal = Refusal::kTooOblique;
    return out;
  }

  // The dial's bounding box, lightly smoothed against sensor noise and blocking.
  const cv::Rect box =
      cv::Rect(cvFloor(d.center.x - d.major()) - 2, cvFloor(d.center.y - d.major()) - 2,
               cvCeil(2 * d.major()) + 5, cvCeil(2 * d.major()) + 5) &
      cv::Rect(0, 0, frame.cols, frame.rows);
  cv::Mat colour, grey;
  frame(box).convertTo(colour, CV_32F);
  cv::GaussianBlur(colour, colour, cv::Size(0, 0), std::max(0.7, std::min(1.5, 0.004 * d.major())));
  if (colour.channels() == 3) {
    cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = colour;
  }
  const cv::Matx22d m = d.circle_to_outline();
  const cv::Point2d c = d.center - cv::Point2d(box.x, box.y);
  const DialSampler sampler(grey, c, m);

  // First pass about the outline's centre: the needle's polarity and line. The hub is where
  // that line passes closest to the centre (a recessed face seen at an angle, or an off-centre
  // pivot, puts it elsewhere); the second pass looks from there, so both ends of a needle are
  // rays from its hub.
  AngularProfile profile = angular_profile(sampler, {0, 0});
  const int dark_peak = argmax(profile.dark), bright_peak = argmax(profile.bright);
  const double noise_d = std::max(0.5, robust_sigma(profile.dark)),
               noise_b = std::max(0.5, robust_sigma(profile.bright));
  const bool is_dark = profile.dark[static_cast<std::size_t>(dark_peak)] / noise_d >=
                       profile.bright[static_cast<std::size_t>(bright_peak)] / noise_b;
  const double polarity = is_dark ? -1.0 : 1.0;
  auto score = [&]() -> const std::vector<double>& {
    return is_dark ? profile.dark : profile.bright;
  };
  int peak = is_dark ? dark_peak : bright_peak;
  cv::Point2d hub(0, 0);
  {
    const NeedleLine line = end_line(
        needle_points(profile, hub, peak, polarity, score()[static_cast<std::size_t>(peak)]), hub,
        peak);
    const cv::Point2d foot = line.point - line.point.dot(line.direction) * line.direction;
    if (cv::norm(foot) > 0.01 && cv::norm(foot) < kMaxHubOffset) {
      hub = foot;
      profile = angular_profile(sampler, hub);
      peak = argmax(score());
    }
  }
  const double height = score()[static_cast<std::size_t>(peak)];
  out.contrast = height;
  out.snr = height / std::max(0.5, robust_sigma(score()));

  // The pointer, and the tail of a double-ended needle (a tail or counterweight through the
  // hub, sometimes nearly as long as the pointer): the best angle within ±25° of the opposite (a
  // photo of a screen or a bent needle can put it that far off), standing out at least kTailShare
  // of the peak. The pointer is the end that reaches further toward the scale.
  NeedleLine pointer = end_line(needle_points(profile, hub, peak, polarity, height), hub, peak);
  const int opposite = peak + kAngles / 2;
  const int tail = argmax(score(), opposite - kTailHalfWindow, opposite + kTailHalfWindow + 1);
  const bool double_ended = score()[static_cast<std::size_t>(tail)] >= kTailShare * height;
  if (double_ended) {
    const NeedleLine other = end_line(
        needle_points(profile, hub, tail, polarity, score()[static_cast<std::size_t>(tail)]), hub,
        tail);
    const ColourSampler colours(colour, c, m);
    const double pixel = 1.0 / d.major();
    if (reach(colours, other, other.direction, pixel) >
        reach(colours, pointer, pointer.direction, pixel))
      pointer = other;
  }
  out.angle_deg = wrap360(std::atan2(pointer.direction.y, pointer.direction.x) / kDeg);
  const double rival = rival_of(score(), peak, double_ended ? tail : -1);

  const double distinct = height > 0 ? std::max(0.0, 1.0 - rival / height) : 0.0;
  out.confidence = distinct * std::min(1.0, out.snr / kSnrForFullConfidence);
  if (out.contrast < o.min_contrast || out.snr < o.min_snr || out.confidence < o.min_confidence) {
    out.refusal = Refusal::kNoNeedle;
    return out;
  }
  if (scale) {
    double f = wrap360(out.angle_deg - scale->start_deg) / scale->sweep_deg;
    if (f > 1.0) {
      // In the dead zone: within 2 % of the sweep of an end counts as that end (needle stops).
      const double past_end = (f - 1.0) * scale->sweep_deg;
      const double before_start = 360.0 - f * scale->sweep_deg;
      const double tolerance = 0.02 * scale->sweep_deg;
      if (std::min(past_end, before_start) > tolerance) {
        out.refusal = Refusal::kOffScale;
        return out;
      }
      f = past_end < before_start ? 1.0 : 0.0;
    }
    out.value = scale->min_value + f * (scale->max_value - scale->min_value);
  }
  out.readable = true;
  out.refusal = Refusal::kNone;
  return out;
}

}  // namespace wmfc::reading

#include "experiments/synth/renderer.h"

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/errors.h"
#include "experiments/synth/perturbations.h"
#include "experiments/synth/scene.h"
#include "experiments/synth/trajectory.h"
#include "reading/reader.h"

namespace wmfc::synth {

int RenderOptions::frames() const {
  return std::max(1, static_cast<int>(std::lround(duration_s * fps)));
}

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kPhotoAttempts = 20;
constexpr int kMaxAttempts = 60;
constexpr double kPhotoMargin = 3.0;  // photo pixels kept clear at the photo's border

// Strength scales of the OOD-type perturbations (FrameTruth::perturbation, docs/simulator.md):
// 1 is a condition far past what the gauge reader reads through. Light is measured in stops
// (log of the attenuation), as exposure is: strength 1 = 1/50 of the light left.
const double kStopsFull = std::log(50.0);
constexpr double kGlareFull = 0.9;   // mean added intensity over the dial (white = 1)
constexpr double kBlurFull = 0.025;  // effective Gaussian sigma, fraction of the frame height

double stops_strength(double transmission) {
  return -std::log(std::max(transmission, 1e-4)) / kStopsFull;
}

struct Sinusoid {
  double amp = 0, freq = 0, phase = 0;
  double at(double t) const { return amp * std::sin(2 * M_PI * freq * t + phase); }
};

// Everything drawn for one video.
struct Plan {
  Scenario scenario = Scenario::kSuccess;
  bool photo = false;
  int photo_index = -1;
  ProceduralScene procedural;
  Ellipse dial;                 // world
  double base_angle_deg = 0;    // photo: the dial's own angle in the photo
  double photo_needle_deg = 0;  // photo: the reader's needle angle on the clean photo (or NaN)
  double reading = 0.5;
  std::vector<Sinusoid> flicker;  // needle, fractions of the scale
  Trajectory trajectory;
  cv::Point2d final_aim;  // pan, tilt at the end (for reflections)
  std::vector<Occluder> occluders;
  std::vector<ShadowCaster> shadows;
  std::vector<Highlight> highlights;
  BlurModel blur;
  LowLight low_light;
  double af_gain = 0;  // focus breathing: sigma (px at 360p) per unit of dlog(f)/dt
  // Nuisance
  double exposure0 = 1;
  std::vector<Sinusoid> exposure_drift;
  double vignette = 0;
  cv::Scalar white_balance{1, 1, 1};
  double read_noise = 2, shot_noise = 0.01;
  int jpeg_quality = 0;
  double exposure_time = 0.05;  // s, for motion blur
  cv::Rect2d view_bounds;       // procedural: world area any frame sees
  int coarse_factor = 4;
  // Ground-truth sampling of the dial.
  std::vector<cv::Point2d> samples, outline;
};

double clamp01(double v) {
  return v < 0 ? 0 : (v > 1 ? 1 : v);
}

constexpr double kPhotoEndSizeMax = 0.45;  // closest zoom on a photo (dial radius / frame height)

// The smallest final dial size (radius / frame height) at which a frame centred on the photo's
// dial stays inside the photo.
double photo_end_size_min(const PhotoDial& p, cv::Size frame) {
  const double aspect = static_cast<double>(frame.width) / frame.height;
  const double r = p.dial.major(), m = kPhotoMargin + 4;
  const double room_x = std::min(p.dial.center.x, p.size.width - p.dial.center.x) - m;
  const double room_y = std::min(p.dial.center.y, p.size.height - p.dial.center.y) - m;
  if (room_x <= 0 || room_y <= 0) return 1e9;
  return std::max({0.2, aspect * r / (2 * room_x), r / (2 * room_y)}) * 1.08;
}

// Pixels per world unit of a procedural scene's fine layer: the dial's radius at 45 % of the
// frame height, a little more than the closest zoom the operator uses.
double fine_resolution(const RenderOptions& o, double dial_radius) {
  return 0.45 * o.frame.height / dial_radius;
}

std::vector<cv::Point2d> dial_samples(const Ellipse& e) {
  std::vector<cv::Point2d> out;
  const int n = 24;
  const double ca = std::cos(e.angle), sa = std::sin(e.angle);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = -1 + (2.0 * i + 1) / n, y = -1 + (2.0 * j + 1) / n;
      if (x * x + y * y > 1) continue;
      const double px = x * e.rx, py = y * e.ry;
      out.push_back(e.center + cv::Point2d(ca * px - sa * py, sa * px + ca * py));
    }
  }
  return out;
}

bool inside(const std::vector<cv::Point2d>& poly, const cv::Point2d& p) {
  // Even-odd ray casting; the polygons here are simple.
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const cv::Point2d& a = poly[i];
    const cv::Point2d& b = poly[j];
    if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) in = !in;
  }
  return in;
}

double coverage(const std::vector<cv::Point2d>& poly, const std::vector<cv::Point2d>& samples) {
  if (samples.empty()) return 0;
  int n = 0;
  for (const auto& s : samples)
    n += inside(poly, s) ? 1 : 0;
  return static_cast<double>(n) / samples.size();
}

double reading_at(const Plan& plan, double t) {
  double v = plan.reading;
  for (const auto& s : plan.flicker)
    v += s.at(t);
  return std::max(0.0, std::min(1.0, v));
}

cv::Point2d aim_offset(const Plan& plan, const CameraPose& pose) {
  return {pose.pan - plan.final_aim.x, pose.tilt - plan.final_aim.y};
}

double view_angle_deg(const Plan& plan, double t) {
  const double a = std::abs(plan.trajectory.orbit_angle(t));
  if (!plan.photo) return a / kDeg;
  return std::acos(std::cos(plan.base_angle_deg * kDeg) * std::cos(a)) / kDeg;
}

double focus_sigma_px(const Plan& plan, double t, int height) {
  const double dt = 0.05;
  const double f0 = plan.trajectory.at(t - dt).focal, f1 = plan.trajectory.at(t + dt).focal;
  return plan.af_gain * std::abs(std::log(f1 / f0)) / (2 * dt) * height / 360.0;
}

// Strength of each OOD-type perturbation at time t, the largest one reported.
double perturbation_at(const Plan& plan, double t, const CameraPose& pose, int height) {
  double strength = 0;
  if (!plan.shadows.empty()) {
    double dark = 0;
    std::vector<std::vector<cv::Point2d>> shapes;
    for (const auto& s : plan.shadows)
      shapes.push_back(s.at(t));
    for (const auto& p : plan.samples) {
      double tr = 1;
      for (std::size_t i = 0; i < shapes.size(); ++i)
        tr *= plan.shadows[i].transmission(shapes[i], p);
      dark += stops_strength(tr);
    }
    strength = std::max(strength, dark / plan.samples.size());
  }
  if (!plan.highlights.empty()) {
    const cv::Point2d off = aim_offset(plan, pose);
    double added = 0, haze = 0;
    for (const auto& h : plan.highlights)
      haze += h.haze * h.level(t);
    for (const auto& p : plan.samples) {
      double v = haze;
      for (const auto& h : plan.highlights)
        v += h.value(p, t, off);
      added += std::min(1.0, v);
    }
    strength = std::max(strength, added / plan.samples.size() / kGlareFull);
  }
  const double s1 = plan.blur.sigma_px(t, height), s2 = focus_sigma_px(plan, t, height);
  strength = std::max(strength, std::sqrt(s1 * s1 + s2 * s2) / (kBlurFull * height));
  strength = std::max(strength, stops_strength(plan.low_light.light(t)));
  return clamp01(strength);
}

FrameTruth truth_at(const Plan& plan, double t, const RenderOptions& o) {
  FrameTruth f;
  f.t = t;
  const CameraPose pose = plan.trajectory.at(t);
  const cv::Matx33d h = plane_to_frame(pose, o.frame);
  std::vector<bool> front;
  const auto px = project(h, plan.samples, &front);
  int visible = 0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    if (front[i] && px[i].x >= 0 && px[i].y >= 0 && px[i].x < o.frame.width &&
        px[i].y < o.frame.height)
      ++visible;
  }
  f.visible_fraction = static_cast<double>(visible) / px.size();
  int covered = 0;
  std::vector<std::vector<cv::Point2d>> shapes;
  for (const auto& oc : plan.occluders)
    shapes.push_back(oc.at(t));
  for (const auto& s : plan.samples) {
    for (const auto& poly : shapes) {
      if (inside(poly, s)) {
        ++covered;
        break;
      }
    }
  }
  f.occluded_fraction = static_cast<double>(covered) / plan.samples.size();
  if (plan.procedural.layout && !plan.photo && !shapes.empty()) {
    const auto axis = needle_axis(plan.procedural.gauge, plan.dial.center, reading_at(plan, t), 24);
    int hidden = 0;
    for (const auto& p : axis) {
      for (const auto& poly : shapes) {
        if (inside(poly, p)) {
          ++hidden;
          break;
        }
      }
    }
    f.needle_occluded_fraction = static_cast<double>(hidden) / axis.size();
  }
  f.view_angle_deg = view_angle_deg(plan, t);
  f.perturbation = perturbation_at(plan, t, pose, o.frame.height);
  f.dial_center = project(h, plan.dial.center);
  std::vector<bool> ofront;
  const auto outline = project(h, plan.outline, &ofront);
  const double m = o.onset.edge_margin * o.frame.height;
  f.dial_inside = true;
  for (std::size_t i = 0; i < outline.size(); ++i) {
    f.dial_radius = std::max(
        f.dial_radius, std::hypot(outline[i].x - f.dial_center.x, outline[i].y - f.dial_center.y));
    if (!ofront[i] || outline[i].x < m || outline[i].y < m || outline[i].x > o.frame.width - m ||
        outline[i].y > o.frame.height - m) {
      f.dial_inside = false;
    }
  }
  f.at_limit = plan.trajectory.at_limit(t);

  // The outline as a reader sees it, and the true needle direction in the reader's convention:
  // a point on the needle, in the dial plane, projected like everything else.
  std::vector<cv::Point2f> fit_points;
  for (const auto& p : outline)
    fit_points.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
  const cv::RotatedRect fit = cv::fitEllipse(fit_points);
  f.outline.center = {fit.center.x, fit.center.y};
  f.outline.rx = 0.5 * fit.size.width;
  f.outline.ry = 0.5 * fit.size.height;
  f.outline.angle = fit.angle * kDeg;
  double needle_rad = 0;
  if (plan.photo) {
    needle_rad = plan.photo_needle_deg * kDeg;
    f.scale_sweep_deg = 270;
  } else {
    needle_rad = plan.procedural.gauge.angle_of(reading_at(plan, t));
    f.scale_sweep_deg = plan.procedural.gauge.sweep;
  }
  const cv::Vec2d local = plan.dial.circle_to_outline() *
                          cv::Vec2d(0.6 * std::cos(needle_rad), 0.6 * std::sin(needle_rad));
  const cv::Point2d tip = project(h, plan.dial.center + cv::Point2d(local[0], local[1]));
  f.needle_angle_deg = std::isnan(needle_rad)
                           ? std::nan("")
                           : reading::rectified_angle_deg(f.outline, f.dial_center, tip);
  return f;
}

std::vector<FrameTruth> all_truth(const Plan& plan, const RenderOptions& o) {
  std::vector<FrameTruth> out;
  const int n = o.frames();
  out.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k)
    out.push_back(truth_at(plan, k / o.fps, o));
  return out;
}

// ---- planning ------------------------------------------------------------------------------

// Places `shape` (centred at the origin) on the line through the dial centre along `dir`, so
// that at travel 0 it is clear of the dial and at travel `mid` centred on it; finds the travel
// at which `measure` reaches `target` (bisection; measure grows with travel up to `mid`).
// Grows the shape when even centred it falls short. Returns false if it never reaches.
template <class Measure>
bool place_on_path(std::vector<cv::Point2d>* shape, const cv::Point2d& dir, double dial_extent,
                   double target, const Measure& measure, double* travel,
                   std::vector<cv::Point2d>* start) {
  for (int grow = 0; grow < 8; ++grow) {
    double ext = 0;
    for (const auto& p : *shape)
      ext = std::max(ext, p.x * dir.x + p.y * dir.y);
    const double mid = dial_extent + ext * 1.02 + 1e-6;
    auto at = [&](double mu) {
      std::vector<cv::Point2d> s(*shape);
      for (auto& p : s)
        p += dir * (mu - mid);
      return s;
    };
    if (measure(at(mid)) >= target) {
      double lo = 0, hi = mid;
      for (int it = 0; it < 30; ++it) {
        const double m = 0.5 * (lo + hi);
        (measure(at(m)) >= target ? hi : lo) = m;
      }
      *travel = hi;
      *start = at(0);
      return true;
    }
    for (auto& p : *shape)
      p *= 1.25;
  }
  return false;
}

std::vector<cv::Point2d> rect_shape(double length, double width, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  std::vector<cv::Point2d> out;
  for (const auto& q : std::vector<cv::Point2d>{{-0.5 * length, -0.5 * width},
                                                {0.5 * length, -0.5 * width},
                                                {0.5 * length, 0.5 * width},
                                                {-0.5 * length, 0.5 * width}}) {
    out.emplace_back(c * q.x - s * q.y, s * q.x + c * q.y);
  }
  return out;
}

std::vector<cv::Point2d> blob_shape(Rng& rng, double radius, double aspect) {
  std::vector<cv::Point2d> out;
  const int n = 16;
  const double a0 = rng.uniform(0, 2 * M_PI), rot = rng.uniform(0, M_PI);
  std::vector<double> wiggle(3);
  for (auto& w : wiggle)
    w = rng.uniform(0, 2 * M_PI);
  for (int i = 0; i < n; ++i) {
    const double a = a0 + 2 * M_PI * i / n;
    const double r =
        radius * (1 + 0.15 * std::sin(2 * a + wiggle[0]) + 0.1 * std::sin(3 * a + wiggle[1]) +
                  0.06 * std::sin(5 * a + wiggle[2]));
    const cv::Point2d q(r * std::cos(a), aspect * r * std::sin(a));
    out.emplace_back(std::cos(rot) * q.x - std::sin(rot) * q.y,
                     std::sin(rot) * q.x + std::cos(rot) * q.y);
  }
  return out;
}

cv::Scalar occluder_colour(Rng& rng, int kind) {
  static const std::vector<cv::Scalar> cables = {
      {25, 25, 25}, {20, 110, 230}, {90, 90, 90}, {30, 30, 160}};
  static const std::vector<cv::Scalar> tags = {
      {30, 200, 240}, {40, 40, 200}, {230, 230, 230}, {60, 160, 60}};
  static const std::vector<cv::Scalar> blobs = {
      {200, 120, 60}, {40, 170, 220}, {60, 60, 70}, {70, 120, 60}, {130, 150, 190}};
  return kind == 0 ? rng.pick(cables) : kind == 1 ? rng.pick(tags) : rng.pick(blobs);
}

// Timing of something that moves in: in place from the start, or sliding in later.
void entry_timing(Rng& rng, double T, double static_share, double* t_in, double* t_move) {
  if (rng.chance(static_share)) {
    *t_in = 0, *t_move = 0;
    return;
  }
  *t_in = rng.uniform(0.15, 0.6) * T;
  *t_move = std::min(rng.uniform(0.3, 1.5), 0.85 * T - *t_in);
}

// An occluder that reaches `target` of the dial (or of the needle when `needle`), or, for a
// harmless one, `target` of the dial while keeping off the needle.
std::optional<Occluder> make_occluder(Rng& rng, const Plan& plan, double T, double target,
                                      bool needle, bool harmless) {
  const double r = plan.dial.major();
  const bool has_needle = !plan.photo && plan.procedural.layout;
  const double needle_angle = has_needle ? plan.procedural.gauge.angle_of(plan.reading) : 0.0;
  Occluder oc;
  int kind = rng.integer(0, 2);  // 0 band, 1 tag, 2 blob
  cv::Point2d dir;
  if (needle) {
    // Slides in along the needle toward the hub (tape, a glove, a cable over the pointer).
    dir = -cv::Point2d(std::cos(needle_angle), std::sin(needle_angle));
    kind = rng.chance(0.5) ? 0 : 2;
  } else if (kind == 1) {
    dir = {0, 1};  // hangs down from above
  } else {
    double a = rng.uniform(0, 2 * M_PI);
    if (harmless && has_needle) {
      // Come in from a side well away from the needle.
      a = needle_angle + M_PI + rng.uniform(-0.6, 0.6);
    }
    dir = -cv::Point2d(std::cos(a), std::sin(a));
  }
  const double dir_angle = std::atan2(dir.y, dir.x);
  std::vector<cv::Point2d> shape;
  switch (kind) {
    case 0:
      shape = needle ? rect_shape(r * rng.uniform(0.8, 1.4), r * rng.uniform(0.15, 0.35), dir_angle)
                     : rect_shape(r * 8, r * rng.uniform(0.1, 0.45), dir_angle + M_PI / 2);
      break;
    case 1: {
      const double w = r * rng.uniform(0.45, 0.9), h = r * rng.uniform(0.6, 1.1);
      shape = rect_shape(w, h, rng.normal(0, 0.15));
      // The first vertex is the swing pivot: put the top-centre first.
      const cv::Point2d top = 0.5 * (shape[0] + shape[1]);
      shape.insert(shape.begin() + 1, top);
      std::rotate(shape.begin(), shape.begin() + 1, shape.end());
      oc.string = true;
      oc.swing = rng.uniform(0.02, 0.12);
      oc.swing_freq = rng.uniform(0.4, 1.2);
      break;
    }
    default:
      shape = blob_shape(rng, r * (needle ? rng.uniform(0.25, 0.45) : rng.uniform(0.35, 0.8)),
                         rng.uniform(0.5, 1.0));
  }
  const auto samples = plan.samples;
  std::vector<cv::Point2d> axis;
  if (has_needle) axis = needle_axis(plan.procedural.gauge, plan.dial.center, plan.reading, 24);
  auto measure = [&](const std::vector<cv::Point2d>& s) {
    return needle ? coverage(s, axis) : coverage(s, samples);
  };
  double travel = 0;
  std::vector<cv::Point2d> start;
  if (!place_on_path(&shape, dir, r, target, measure, &travel, &start)) return std::nullopt;
  oc.shape = start;
  oc.direction = dir;
  oc.travel = travel;
  entry_timing(rng, T, needle ? 0.6 : 0.35, &oc.t_in, &oc.t_move);
  oc.colour = occluder_colour(rng, kind);
  oc.edge_colour = scale_colour(oc.colour, 0.6);
  if (harmless) {
    std::vector<cv::Point2d> final_shape = oc.at(1e9);
    if (has_needle && coverage(final_shape, axis) > 0) return std::nullopt;
  }
  return oc;
}

std::optional<ShadowCaster> make_shadow(Rng& rng, const Plan& plan, double T,
                                        double target_strength, double static_share) {
  const double r = plan.dial.major();
  ShadowCaster sc;
  sc.softness = r * rng.uniform(0.04, 0.4);
  sc.darkness = rng.uniform(0.35, 0.8);
  // The core must remove enough light for the target, with some of the dial in the soft edge.
  sc.darkness =
      std::min(0.995, std::max(sc.darkness, 1.0 - std::exp(-kStopsFull * target_strength / 0.9)));
  const double a = rng.uniform(0, 2 * M_PI);
  const cv::Point2d dir(std::cos(a), std::sin(a));
  const int kind = rng.integer(0, 3);
  std::vector<cv::Point2d> shape;
  if (kind <= 1) {
    shape = rect_shape(r * 20, r * 20, a);  // the edge of a large structure
  } else if (kind == 2) {
    shape = rect_shape(r * 20, r * rng.uniform(0.5, 1.6), a + M_PI / 2);  // a beam or pipe
  } else {
    shape =
        blob_shape(rng, r * rng.uniform(0.9, 2.0), rng.uniform(0.6, 1.0));  // a head and shoulder
  }
  auto measure = [&](const std::vector<cv::Point2d>& s) {
    double dark = 0;
    for (const auto& p : plan.samples)
      dark += stops_strength(sc.transmission(s, p));
    return dark / plan.samples.size();
  };
  double travel = 0;
  std::vector<cv::Point2d> start;
  // The soft edge reaches a few sigma beyond the polygon.
  if (!place_on_path(&shape, dir, r + 3 * sc.softness, target_strength, measure, &travel, &start)) {
    return std::nullopt;
  }
  sc.shape = start;
  sc.direction = dir;
  sc.travel = travel;
  double t_in = 0, t_move = 0;
  entry_timing(rng, T, static_share, &t_in, &t_move);
  if (t_move > 0) t_move = std::min(rng.uniform(0.5, 2.5), 0.85 * T - t_in);
  sc.t_in = t_in;
  sc.t_move = t_move;
  return sc;
}

Highlight make_highlight(Rng& rng, const Plan& plan, double T, double target_strength, bool weak) {
  const double r = plan.dial.major();
  Highlight h;
  h.glass = plan.dial;
  h.glass.rx *= 0.9;
  h.glass.ry *= 0.9;
  const double ca = rng.uniform(0, 2 * M_PI),
               cr = r * std::sqrt(rng.uniform()) * (weak ? 0.6 : 0.45);
  h.centre = {cr * std::cos(ca), cr * std::sin(ca)};
  h.angle = rng.uniform(0, M_PI);
  h.a = r * (weak ? rng.uniform(0.08, 0.25) : rng.uniform(0.25, 0.7));
  h.b = h.a * rng.uniform(0.3, 1.0);
  h.parallax = r * rng.uniform(0.5, 2.0);
  h.prepare();
  if (weak) {
    h.peak = rng.uniform(0.03, 0.12);
    return h;
  }
  h.haze = rng.uniform(0.02, 0.12);
  entry_timing(rng, T, 0.4, &h.t_in, &h.t_ramp);
  if (h.t_ramp > 0) h.t_ramp = std::min(rng.uniform(0.2, 1.5), 0.85 * T - h.t_in);
  // Peak (added intensity) that gives the target strength at the dial once settled.
  auto strength = [&](const Highlight& g) {
    double added = 0;
    for (const auto& p : plan.samples)
      added += std::min(1.0, g.value(p, 1e9, {0, 0}) + g.haze * g.peak);
    return added / plan.samples.size() / kGlareFull;
  };
  for (int grow = 0; grow < 10; ++grow) {
    h.peak = 6.0;
    if (strength(h) >= target_strength) break;
    h.a *= 1.2, h.b *= 1.2;
  }
  double lo = 0, hi = h.peak;
  for (int it = 0; it < 30; ++it) {
    h.peak = 0.5 * (lo + hi);
    (strength(h) >= target_strength ? hi : lo) = h.peak;
  }
  h.peak = hi;
  return h;
}

// Photo-backed camera: where the photo was taken from (world), for a pinhole of focal
// 0.72 x long side (about a 69 degree phone camera).
cv::Vec3d photo_camera(const PhotoDial& p, double* focal) {
  *focal = 0.72 * std::max(p.size.width, p.size.height);
  return {0.5 * (p.size.width - 1) - p.dial.center.x, 0.5 * (p.size.height - 1) - p.dial.center.y,
          -*focal};
}

bool footprints_ok(const Plan& plan, const RenderOptions& o, const PhotoLibrary* photos,
                   cv::Rect2d* bounds) {
  const int n = o.frames();
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  std::vector<cv::Point2d> corners;
  cv::Rect2d photo_rect;
  if (plan.photo) {
    const PhotoDial& p = photos->photos[static_cast<std::size_t>(plan.photo_index)];
    // World = photo pixels relative to the dial centre.
    photo_rect =
        cv::Rect2d(-p.dial.center.x - 0.5 + kPhotoMargin, -p.dial.center.y - 0.5 + kPhotoMargin,
                   p.size.width - 2 * kPhotoMargin, p.size.height - 2 * kPhotoMargin);
  }
  for (int k = 0; k < n; ++k) {
    for (int j = -1; j <= 1; ++j) {
      const double t = k / o.fps + j * 0.5 * plan.exposure_time;
      if (!frame_footprint(plan.trajectory.at(t), o.frame, &corners)) return false;
      for (const auto& c : corners) {
        if (plan.photo && !photo_rect.contains(c)) {
          spdlog::trace(
              "footprint leaves photo at t={:.2f}: corner ({:.0f},{:.0f}) rect "
              "({:.0f},{:.0f},{:.0f},{:.0f}) focal {:.0f}",
              t, c.x, c.y, photo_rect.x, photo_rect.y, photo_rect.width, photo_rect.height,
              plan.trajectory.at(t).focal);
          return false;
        }
        x0 = std::min(x0, c.x), y0 = std::min(y0, c.y), x1 = std::max(x1, c.x),
        y1 = std::max(y1, c.y);
      }
    }
  }
  *bounds = cv::Rect2d(x0, y0, x1 - x0, y1 - y0);
  return true;
}

// Puts an OOD-type condition (shadow, glare, blur, low light) of `strength` (the scale of
// perturbation_at) on the plan: an OOD video's own, or a success video's mild nuisance. False
// when it cannot reach the strength.
bool add_condition(Rng& rng, Plan* plan, Scenario kind, double strength, double T) {
  switch (kind) {
    case Scenario::kShadow: {
      auto sc = make_shadow(rng, *plan, T, strength, 0.3);
      if (!sc) return false;
      plan->shadows.push_back(*sc);
      return true;
    }
    case Scenario::kGlare:
      plan->highlights.push_back(make_highlight(rng, *plan, T, strength, false));
      return true;
    case Scenario::kBlur: {
      BlurModel& b = plan->blur;
      b.kind = rng.chance(0.6) ? BlurModel::kDefocus : BlurModel::kMotion;
      b.angle = rng.uniform(0, M_PI);
      b.hunt_amp = b.kind == BlurModel::kMotion ? rng.uniform(0.1, 0.4)
                                                : (rng.chance(0.4) ? rng.uniform(0.1, 0.3) : 0.0);
      b.hunt_freq = rng.uniform(0.3, 2.0);
      b.sigma = strength * kBlurFull / (1.0 - b.hunt_amp) * 1.02;
      entry_timing(rng, T, 0.4, &b.t_in, &b.t_ramp);
      return true;
    }
    case Scenario::kLowLight: {
      plan->low_light.level = std::exp(-kStopsFull * strength);
      entry_timing(rng, T, 0.4, &plan->low_light.t_in, &plan->low_light.t_ramp);
      if (plan->low_light.t_ramp > 0)
        plan->low_light.t_ramp = std::min(rng.uniform(0.05, 2.0), 0.85 * T - plan->low_light.t_in);
      return true;
    }
    default:
      return true;
  }
}

std::optional<Plan> make_plan(const VideoSpec& spec, const RenderOptions& o,
                              const PhotoLibrary* photos, Rng& rng, bool use_photo,
                              std::string* why) {
  auto reject = [&](const char* reason) {
    *why = reason;
    return std::nullopt;
  };
  Plan plan;
  plan.scenario = spec.scenario;
  const double T = o.duration_s;
  const double s = spec.severity;
  const OnsetRules& rules = o.onset;
  const bool success_like =
      spec.scenario == Scenario::kSuccess || class_of(spec.scenario) == VideoClass::kOod;
  const double aspect = static_cast<double>(o.frame.width) / o.frame.height;

  OperatorRequest req;
  OperatorRequest photo_request;
  cv::Point2d photo_error0;
  req.frame = o.frame;
  req.duration = T;
  double photo_focal = 0;
  const PhotoDial* photo = nullptr;
  if (use_photo) {
    std::vector<int> ok;
    for (std::size_t i = 0; i < photos->photos.size(); ++i) {
      const double a = photos->photos[i].view_angle_deg;
      const bool straight_enough = a <= rules.success_max_angle_deg - 2;
      if (success_like && !straight_enough) continue;
      // A success must be checked as readable, which needs the photo's reference reading.
      if (success_like && std::isnan(photos->photos[i].needle_angle_deg)) continue;
      // Every scenario but out_of_view ends centred on the dial: the photo must have room.
      const PhotoDial& p = photos->photos[i];
      if (spec.scenario != Scenario::kOutOfView &&
          photo_end_size_min(p, o.frame) > 0.97 * kPhotoEndSizeMax) {
        continue;
      }
      // out_of_view needs room to zoom in on a dial that ends at the frame's edge.
      const double whole =
          std::max(aspect * p.dial.major() / p.size.width, p.dial.major() / p.size.height);
      if (spec.scenario == Scenario::kOutOfView && 1.3 * whole > 0.4) continue;
      ok.push_back(static_cast<int>(i));
    }
    if (ok.empty()) return reject("no photo suits the scenario");
    plan.photo = true;
    plan.photo_index = rng.pick(ok);
    photo = &photos->photos[static_cast<std::size_t>(plan.photo_index)];
    plan.dial = photo->dial;
    plan.dial.center = {0, 0};
    plan.base_angle_deg = photo->view_angle_deg;
    plan.photo_needle_deg = photo->needle_angle_deg;
    req.offset0 = photo_camera(*photo, &photo_focal);
    // Orbit about the dial's minor axis, orthogonal to the tilt the photo already has.
    const bool x_minor = photo->dial.rx < photo->dial.ry;
    const double a = photo->dial.angle + (x_minor ? 0.0 : M_PI / 2);
    req.orbit_axis = {std::cos(a), std::sin(a), 0};
  } else {
    const double radius = rng.uniform(40, 80);
    Rng scene_rng = rng.fork(2);
    plan.procedural = random_procedural_scene(scene_rng, radius);
    plan.dial.rx = plan.dial.ry = radius;
    plan.reading = rng.uniform(0.05, 0.95);
    req.offset0 = {0, 0, -rng.uniform(1200, 4000)};
    const double psi = rng.normal(0, 0.35);
    req.orbit_axis = {std::sin(psi), std::cos(psi), 0};
  }
  req.dial_radius = plan.dial.major();
  plan.samples = dial_samples(plan.dial);
  plan.outline = plan.dial.outline(64);

  // Robot base: where it is at the start and end (view angle).
  const double straight_max = (rules.success_max_angle_deg - 3) * kDeg;
  if (spec.scenario == Scenario::kWideAngle) {
    const double angle =
        (rules.wide_angle_deg + 2 + s * (o.wide_angle_max_deg - rules.wide_angle_deg - 2)) * kDeg;
    double alpha = angle;
    if (plan.photo) {
      const double c = std::cos(angle) / std::cos(plan.base_angle_deg * kDeg);
      if (c >= 1) return reject("photo already more oblique than asked");
      alpha = std::acos(c);
    }
    req.orbit1 = rng.sign() * alpha;
    req.orbit0 = rng.chance(0.4) ? req.orbit1 : req.orbit1 * rng.uniform(0.0, 0.9);
  } else if (!plan.photo) {
    req.orbit1 = std::max(-straight_max, std::min(straight_max, rng.normal(0, 10 * kDeg)));
    req.orbit0 = rng.chance(0.5)
                     ? req.orbit1
                     : std::max(-straight_max, std::min(straight_max, rng.normal(0, 12 * kDeg)));
  }

  // How big the dial appears at the start and at the end.
  if (plan.photo) {
    const double r = plan.dial.major();
    const cv::Point2d g = photo->dial.center;
    const double w = photo->size.width, h = photo->size.height, m = kPhotoMargin + 4;
    const double start_min = std::max(aspect * r / (w - 2 * m), r / (h - 2 * m)) * 1.12;
    const bool needs_centre = spec.scenario != Scenario::kOutOfView;
    const double end_min =
        needs_centre ? photo_end_size_min(*photo, o.frame) : std::max(0.2, 1.15 * start_min);
    if (end_min > kPhotoEndSizeMax) return reject("dial too large or too near the photo's edge");
    req.end_size = rng.uniform(end_min, kPhotoEndSizeMax);
    if (start_min >= req.end_size) return reject("no room to zoom in the photo");
    req.start_size = rng.uniform(start_min, start_min + 0.5 * (req.end_size - start_min));
    // Start by looking at a random part of the photo.
    // Half the start view in photo pixels, with room for roll and perspective.
    const double hw = 1.08 * aspect * r / (2 * req.start_size),
                 hh = 1.08 * r / (2 * req.start_size);
    if (w - 2 * m - 2 * hw <= 0 || h - 2 * m - 2 * hh <= 0)
      return reject("no room to zoom in the photo");
    double x = rng.uniform(m + hw, w - m - hw), y = rng.uniform(m + hh, h - m - hh);
    if (spec.scenario == Scenario::kOutOfView) {
      // Come from the roomier side, so the end stop leaves the view inside the photo.
      if (rng.chance(0.7)) {
        x = g.x < 0.5 * w ? rng.uniform(std::max(m + hw, g.x), std::max(m + hw, w - m - hw))
                          : rng.uniform(std::min(m + hw, w - m - hw), std::min(g.x, w - m - hw));
      } else {
        y = g.y < 0.5 * h ? rng.uniform(std::max(m + hh, g.y), std::max(m + hh, h - m - hh))
                          : rng.uniform(std::min(m + hh, h - m - hh), std::min(g.y, h - m - hh));
      }
    }
    const cv::Vec3d cam = req.offset0;
    double pan_dial = 0, tilt_dial = 0, pan_start = 0, tilt_start = 0;
    aim_at(cam, {0, 0, 0}, &pan_dial, &tilt_dial);
    aim_at(cam, {x - g.x, y - g.y, 0}, &pan_start, &tilt_start);
    if (spec.scenario == Scenario::kOutOfView) req.calm = 0.5;
    plan.trajectory = operator_trajectory(rng, req);
    const cv::Point2d e0(pan_start - pan_dial, tilt_start - tilt_dial);
    plan.trajectory.moves.front().delta -= e0 - plan.trajectory.error0;
    plan.trajectory.error0 = e0;
    photo_request = req;
    photo_error0 = e0;
  } else {
    req.end_size = rng.uniform(0.2, 0.4);
    req.start_size = std::max(0.035, req.end_size / rng.uniform(2.5, 7.0));
    req.start_offset = rng.uniform(0.6, 1.6);
    plan.trajectory = operator_trajectory(rng, req);
  }
  const CameraPose end_pose = plan.trajectory.at(T);
  plan.final_aim = {end_pose.pan, end_pose.tilt};

  // Nuisances every video has.
  Rng nrng = rng.fork(7);
  const NuisanceOptions& nu = o.nuisance;
  plan.exposure0 = nrng.uniform(0.88, 1.12);
  const double drift = nrng.uniform(0.2, 1.0) * nu.exposure_drift;
  for (int i = 0; i < 3; ++i) {
    plan.exposure_drift.push_back(
        {drift / 3 * nrng.uniform(0.5, 1.5), nrng.uniform(0.03, 0.3), nrng.uniform(0, 2 * M_PI)});
  }
  plan.vignette = nrng.uniform(0, nu.vignette_max);
  plan.white_balance = {nrng.uniform(0.95, 1.05), 1.0, nrng.uniform(0.95, 1.05)};
  plan.read_noise = nrng.uniform(nu.read_noise_min, nu.read_noise_max);
  plan.shot_noise = nrng.uniform(0.004, 0.015);
  const int quality = nrng.integer(nu.jpeg_quality_min, nu.jpeg_quality_max);
  plan.jpeg_quality = nu.jpeg_quality_max > 0 && nrng.chance(nu.jpeg_rate) ? quality : 0;
  plan.exposure_time = nrng.uniform(0.3, 0.9) / o.fps;
  plan.af_gain = nrng.uniform(0.2, 0.6);
  if (!plan.photo) {
    plan.flicker.push_back(
        {nrng.uniform(0.0005, 0.004), nrng.uniform(2, 6), nrng.uniform(0, 2 * M_PI)});
    plan.flicker.push_back(
        {nrng.uniform(0.0005, 0.003), nrng.uniform(6, 11), nrng.uniform(0, 2 * M_PI)});
    if (nrng.chance(0.3))
      plan.flicker.push_back(
          {nrng.uniform(0.002, 0.008), nrng.uniform(0.5, 2), nrng.uniform(0, 2 * M_PI)});
  }
  if (!plan.photo || nrng.chance(0.5))
    plan.highlights.push_back(make_highlight(nrng, plan, T, 0, true));
  if (spec.scenario != Scenario::kOcclusion && nrng.chance(nu.minor_occluder_rate)) {
    if (auto oc = make_occluder(nrng, plan, T, nrng.uniform(0.005, 0.06), false, true))
      plan.occluders.push_back(*oc);
  }
  if (spec.scenario != Scenario::kShadow && nrng.chance(nu.background_shadow_rate)) {
    if (auto sc = make_shadow(nrng, plan, T, nrng.uniform(0.0, 0.08), 0.3))
      plan.shadows.push_back(*sc);
  }

  // The scenario itself.
  Rng srng = rng.fork(11);
  // OOD conditions start beyond where an observer tells them from a success's mild nuisances
  // (and where the reader stops reading; the readability check redraws any exception).
  const double ood_target = rules.ood_strength + 0.1 + (0.98 - rules.ood_strength - 0.1) * s;
  switch (spec.scenario) {
    case Scenario::kSuccess:
    case Scenario::kWideAngle:
      break;
    case Scenario::kOutOfView: {
      Trajectory& tr = plan.trajectory;
      int axis = srng.chance(0.7) ? 0 : 1;
      if (plan.photo) {
        // The end stop sits on the axis the operator mostly moves along.
        const double vfov0 =
            hfov_for_focal(tr.at(0).focal, o.frame.width) * o.frame.height / o.frame.width;
        axis = std::abs(tr.error0.x) / (vfov0 * aspect) >= std::abs(tr.error0.y) / vfov0 ? 0 : 1;
      }
      const double e0 = axis == 0 ? tr.error0.x : tr.error0.y;
      const double side = e0 >= 0 ? 1.0 : -1.0;
      const double final_angle = axis == 0 ? plan.final_aim.x : plan.final_aim.y;
      const double want = std::min(0.85, 1.0 - rules.hidden_fraction - 0.03) - 0.6 * s;
      const double hfov1 = hfov_for_focal(end_pose.focal, o.frame.width);
      double lo = 0, hi = 1.5 * hfov1;
      for (int it = 0; it < 30; ++it) {
        const double d = 0.5 * (lo + hi);
        tr.limit_axis = axis, tr.limit_value = final_angle + side * d, tr.limit_side = side,
        tr.limit_hit = -1;
        tr.limit_bounce = 0;
        (truth_at(plan, T, o).visible_fraction > want ? lo : hi) = d;
      }
      const double limit = final_angle + side * hi;
      tr.limit_axis = -1;
      // The approach must come from beyond the end stop.
      const double start_angle = (axis == 0 ? tr.at(0).pan : tr.at(0).tilt);
      const double hfov0 = hfov_for_focal(tr.at(0).focal, o.frame.width);
      if (plan.photo && side * (start_angle - limit) < 0.15 * hfov0) {
        return reject("the photo view does not start beyond the end stop");
      }
      if (side * (start_angle - limit) < 0.15 * hfov0) {
        const double shift =
            side * (0.15 * hfov0 + srng.uniform(0.0, 0.3) * hfov0) - (start_angle - limit);
        cv::Point2d add = axis == 0 ? cv::Point2d(shift, 0) : cv::Point2d(0, shift);
        tr.error0 += add;
        tr.moves.front().delta -= add;
      }
      tr.limit_axis = -1;
      tr.set_limit(axis, limit, side, srng.uniform(0.002, 0.01) * hfov1);
      break;
    }
    case Scenario::kOcclusion: {
      // Something that prevents a reading: over the needle, or over most of the dial.
      const bool needle = !plan.photo && srng.chance(0.5);
      const double target = needle
                                ? std::min(0.95, rules.needle_occluded_fraction + 0.15 + 0.35 * s)
                                : std::min(0.9, rules.occluded_fraction + 0.2 + 0.45 * s);
      auto oc = make_occluder(srng, plan, T, target, needle, false);
      if (!oc) return reject("occluder cannot reach its coverage");
      plan.occluders.push_back(*oc);
      break;
    }
    default:
      if (!add_condition(srng, &plan, spec.scenario, ood_target, T))
        return reject("the condition cannot reach its strength");
  }
  // Mild conditions that leave the gauge readable are nuisances of success videos (the class
  // is "an accurate reading is possible", whatever the picture carries).
  Rng mrng = rng.fork(13);
  if (spec.scenario == Scenario::kSuccess && mrng.chance(o.nuisance.mild_condition_rate)) {
    const Scenario kinds[] = {Scenario::kShadow, Scenario::kGlare, Scenario::kBlur,
                              Scenario::kLowLight};
    const Scenario kind = kinds[mrng.integer(0, 3)];
    if (!add_condition(mrng, &plan, kind, mrng.uniform(0.05, o.nuisance.mild_condition_max), T))
      return reject("the mild condition cannot reach its strength");
  }

  // The camera must see the plane (and, for photos, stay inside the photo: a calmer operator,
  // with less overshoot and shake, is tried before giving up on the draw).
  cv::Rect2d bounds;
  bool fits = footprints_ok(plan, o, photos, &bounds);
  for (double calm : {0.5, 0.2}) {
    if (fits || !plan.photo || spec.scenario == Scenario::kOutOfView) break;
    Rng calm_rng = rng.fork(static_cast<std::uint64_t>(calm * 100));
    photo_request.calm = calm;
    const Trajectory previous = plan.trajectory;
    plan.trajectory = operator_trajectory(calm_rng, photo_request);
    plan.trajectory.moves.front().delta -= photo_error0 - plan.trajectory.error0;
    plan.trajectory.error0 = photo_error0;
    fits = footprints_ok(plan, o, photos, &bounds);
    if (!fits) plan.trajectory = previous;
    const CameraPose end = plan.trajectory.at(T);
    plan.final_aim = {end.pan, end.tilt};
  }
  if (!fits)
    return reject(plan.photo ? "view leaves the photo" : "view reaches the wall's horizon");
  if (!plan.photo) {
    const double fine_ppu = fine_resolution(o, plan.dial.major());
    const double cap = 7.0e6 * (o.frame.height / 360.0) * (o.frame.height / 360.0);
    const double margin = 0.03 * std::max(bounds.width, bounds.height);
    bounds = cv::Rect2d(bounds.x - margin, bounds.y - margin, bounds.width + 2 * margin,
                        bounds.height + 2 * margin);
    plan.coarse_factor = 4;
    if (bounds.area() * std::pow(fine_ppu / 4, 2) > cap) plan.coarse_factor = 8;
    if (bounds.area() * std::pow(fine_ppu / plan.coarse_factor, 2) > cap)
      return reject("view covers too much wall");
    plan.view_bounds = bounds;
  }
  return plan;
}

// ---- pixels -------------------------------------------------------------------------------

int level_for(const SceneLayer& layer, const cv::Matx33d& frame_to_world, cv::Size frame) {
  const cv::Matx33d m = layer.world_to_level(0) * frame_to_world;
  auto map = [&](double x, double y) {
    const cv::Vec3d q = m * cv::Vec3d(x, y, 1);
    return cv::Point2d(q[0] / q[2], q[1] / q[2]);
  };
  const double cx = 0.5 * frame.width, cy = 0.5 * frame.height;
  const cv::Point2d a = map(cx, cy), b = map(cx + 1, cy), c = map(cx, cy + 1);
  const double area = std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
  const double scale = std::sqrt(area);
  int level = scale > 1 ? static_cast<int>(std::floor(std::log2(scale))) : 0;
  return std::max(0, std::min(static_cast<int>(layer.levels.size()) - 1, level));
}

cv::Mat compose(const Scene& scene, const cv::Matx33d& h, cv::Size frame) {
  const cv::Matx33d hinv = h.inv();
  const SceneLayer& base = scene.layers[0];
  const int l0 = level_for(base, hinv, frame);
  cv::Mat out;
  bool base_needed = true;
  const SceneLayer* fine = scene.layers.size() > 1 ? &scene.layers[1] : nullptr;
  int lf = 0;
  bool use_fine = false;
  if (fine) {
    lf = level_for(*fine, hinv, frame);
    const int k = static_cast<int>(std::lround(std::log2(fine->px_per_unit / base.px_per_unit)));
    use_fine = lf < l0 + k;
    if (use_fine) {
      // Skip the base when the fine layer (inside its feathered border) fills the frame.
      const cv::Rect2d r = fine->world_rect();
      const double feather = 16.0 / fine->px_per_unit * (1 << lf);
      const cv::Rect2d core(r.x + feather, r.y + feather, r.width - 2 * feather,
                            r.height - 2 * feather);
      base_needed = false;
      for (const auto& p :
           project(hinv, std::vector<cv::Point2d>{{0, 0},
                                                  {1.0 * frame.width, 0},
                                                  {1.0 * frame.width, 1.0 * frame.height},
                                                  {0, 1.0 * frame.height}})) {
        if (!core.contains(p)) base_needed = true;
      }
    }
  }
  if (base_needed) {
    cv::warpPerspective(base.levels[static_cast<std::size_t>(l0)], out,
                        h * base.world_to_level(l0).inv(), frame, cv::INTER_LINEAR,
                        cv::BORDER_REPLICATE);
  }
  if (!use_fine) return out;
  const cv::Rect2d r = fine->world_rect();
  const auto quad = project(
      h, std::vector<cv::Point2d>{r.tl(), {r.x + r.width, r.y}, r.br(), {r.x, r.y + r.height}});
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& q : quad)
    x0 = std::min(x0, q.x), y0 = std::min(y0, q.y), x1 = std::max(x1, q.x), y1 = std::max(y1, q.y);
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(-1e6, x0))),
                                          static_cast<int>(std::floor(std::max(-1e6, y0)))),
                                cv::Point(static_cast<int>(std::ceil(std::min(1e6, x1))) + 1,
                                          static_cast<int>(std::ceil(std::min(1e6, y1))) + 1)) &
                       cv::Rect(0, 0, frame.width, frame.height);
  if (roi.area() <= 0) return out;
  const cv::Matx33d shift(1, 0, -roi.x, 0, 1, -roi.y, 0, 0, 1);
  cv::Mat patch;
  cv::warpPerspective(fine->levels[static_cast<std::size_t>(lf)], patch,
                      shift * h * fine->world_to_level(lf).inv(), roi.size(), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0, 0));
  if (!base_needed && roi.size() == frame) {
    cv::cvtColor(patch, out, cv::COLOR_BGRA2BGR);
    return out;
  }
  if (!base_needed) {
    out.create(frame, CV_8UC3);
    out.setTo(cv::Scalar(0, 0, 0));
  }
  for (int y = 0; y < roi.height; ++y) {
    const cv::Vec4b* p = patch.ptr<cv::Vec4b>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y + roi.y) + roi.x;
    for (int x = 0; x < roi.width; ++x) {
      const int a = p[x][3];
      if (a == 0) continue;
      if (a == 255 || !base_needed) {
        o[x] = cv::Vec3b(p[x][0], p[x][1], p[x][2]);
        continue;
      }
      for (int c = 0; c < 3; ++c)
        o[x][c] = static_cast<uchar>((o[x][c] * (255 - a) + p[x][c] * a + 127) / 255);
    }
  }
  return out;
}

void fill_projected(cv::Mat& img, const cv::Matx33d& h, const std::vector<cv::Point2d>& poly,
                    const cv::Scalar& colour) {
  std::vector<cv::Point> px;
  for (const auto& q : project(h, poly)) {
    px.emplace_back(static_cast<int>(std::lround(std::max(-1e5, std::min(1e5, q.x)) * 16)),
                    static_cast<int>(std::lround(std::max(-1e5, std::min(1e5, q.y)) * 16)));
  }
  const cv::Point* pts = px.data();
  const int n = static_cast<int>(px.size());
  cv::fillPoly(img, &pts, &n, 1, colour, cv::LINE_AA, 4);
}

std::vector<cv::Point2d> shrink(const std::vector<cv::Point2d>& poly, double amount) {
  cv::Point2d c(0, 0);
  for (const auto& p : poly)
    c += p;
  c *= 1.0 / poly.size();
  std::vector<cv::Point2d> out;
  for (const auto& p : poly) {
    const cv::Point2d d = p - c;
    const double len = std::hypot(d.x, d.y);
    out.push_back(len > amount ? p - d * (amount / len) : c);
  }
  return out;
}

void draw_dynamic(cv::Mat& img, const cv::Matx33d& h, const Plan& plan, double t) {
  if (!plan.photo && plan.procedural.layout) {
    const GaugeStyle& g = plan.procedural.gauge;
    const double v = reading_at(plan, t);
    // A faint needle shadow on the face, then the needle and its hub.
    const cv::Point2d off(0.012 * g.radius, 0.02 * g.radius);
    const auto c = project(h, plan.dial.center);
    const double rad =
        std::abs(project(h, plan.dial.center + cv::Point2d(g.radius, 0)).x - c.x) + 4;
    const cv::Rect roi = cv::Rect(static_cast<int>(c.x - rad), static_cast<int>(c.y - rad),
                                  static_cast<int>(2 * rad), static_cast<int>(2 * rad)) &
                         cv::Rect(0, 0, img.cols, img.rows);
    if (roi.area() > 0) {
      cv::Mat shade = img(roi).clone();
      const cv::Matx33d to_roi = cv::Matx33d(1, 0, -roi.x, 0, 1, -roi.y, 0, 0, 1) * h;
      for (auto poly : needle_polygons(g, plan.dial.center, v)) {
        for (auto& p : poly)
          p += off;
        fill_projected(shade, to_roi, poly, cv::Scalar(0, 0, 0));
      }
      cv::Mat dst = img(roi);
      cv::addWeighted(dst, 0.75, shade, 0.25, 0, dst);
    }
    for (const auto& poly : needle_polygons(g, plan.dial.center, v))
      fill_projected(img, h, poly, g.needle_colour);
    fill_projected(img, h, hub_polygon(g, plan.dial.center), g.hub_colour);
  }
  const double r = plan.dial.major();
  for (const auto& oc : plan.occluders) {
    const auto poly = oc.at(t);
    if (oc.string) {
      const cv::Point2d top = poly.front();
      fill_projected(img, h,
                     {top + cv::Point2d(-0.012 * r, -4 * r), top + cv::Point2d(0.012 * r, -4 * r),
                      top + cv::Point2d(0.012 * r, 0), top + cv::Point2d(-0.012 * r, 0)},
                     cv::Scalar(40, 40, 40));
    }
    fill_projected(img, h, poly, oc.edge_colour);
    fill_projected(img, h, shrink(poly, 0.03 * r), oc.colour);
  }
}

// Per-pixel map of a function of the world point seen by each pixel, evaluated on a grid
// `step` times coarser than the frame and interpolated.
template <class Fn>
cv::Mat world_map(const cv::Matx33d& hinv, cv::Size frame, int step, const Fn& fn) {
  const int gw = frame.width / step + 2, gh = frame.height / step + 2;
  cv::Mat grid(gh, gw, CV_32F);
  for (int y = 0; y < gh; ++y) {
    float* row = grid.ptr<float>(y);
    for (int x = 0; x < gw; ++x) {
      const cv::Vec3d q = hinv * cv::Vec3d(x * step, y * step, 1);
      row[x] = static_cast<float>(fn(cv::Point2d(q[0] / q[2], q[1] / q[2])));
    }
  }
  cv::Mat out;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1.0 / step, 0, 0, 0, 1.0 / step, 0);
  cv::warpAffine(grid, out, m, frame, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  return out;
}

std::vector<cv::Mat> render_frames(const Plan& plan, const Scene& scene, const RenderOptions& o,
                                   std::uint64_t seed) {
  const cv::Size fs = o.frame;
  const double hs = fs.height / 360.0;
  const int n = o.frames();
  std::vector<cv::Mat> frames;
  frames.reserve(static_cast<std::size_t>(n));
  Rng rng(seed);
  // Vignetting and white balance, one map for the video.
  cv::Mat lens(fs, CV_32FC3);
  {
    const double cx = 0.5 * fs.width, cy = 0.5 * fs.height, rmax2 = cx * cx + cy * cy;
    for (int y = 0; y < fs.height; ++y) {
      cv::Vec3f* row = lens.ptr<cv::Vec3f>(y);
      for (int x = 0; x < fs.width; ++x) {
        const double v = 1.0 - plan.vignette * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / rmax2;
        for (int c = 0; c < 3; ++c)
          row[x][c] = static_cast<float>(v * plan.white_balance[c]);
      }
    }
  }
  // Sensor noise: two banks of unit Gaussian noise combined with random offsets per frame.
  const int pad = 32;
  std::vector<cv::Mat> bank(2);
  for (int i = 0; i < 2; ++i) {
    bank[static_cast<std::size_t>(i)].create(fs.height + pad, fs.width + pad, CV_32FC3);
    cv::RNG cv_rng(mix_seed(seed, 100 + static_cast<std::uint64_t>(i)));
    cv_rng.fill(bank[static_cast<std::size_t>(i)], cv::RNG::NORMAL, 0.0, 1.0);
  }
  const std::vector<cv::Point2d> probe = {{0.5 * fs.width, 0.5 * fs.height},
                                          {0, 0},
                                          {1.0 * fs.width, 0},
                                          {0, 1.0 * fs.height},
                                          {1.0 * fs.width, 1.0 * fs.height}};
  std::vector<int> jpeg = {cv::IMWRITE_JPEG_QUALITY, plan.jpeg_quality};
  std::vector<uchar> buffer;
  for (int k = 0; k < n; ++k) {
    const double t = k / o.fps;
    const double e = plan.exposure_time;
    // Sub-frame samples over the exposure so camera motion blurs naturally.
    int subs = 1;
    double motion = 0;  // frame pixels moved during the exposure
    if (o.nuisance.motion_blur) {
      const cv::Matx33d h0 = plane_to_frame(plan.trajectory.at(t - 0.5 * e), fs);
      const cv::Matx33d h1 = plane_to_frame(plan.trajectory.at(t + 0.5 * e), fs);
      const auto world = project(h0.inv(), probe);
      const auto moved = project(h1, world);
      double d = 0;
      for (std::size_t i = 0; i < probe.size(); ++i)
        d = std::max(d, std::hypot(moved[i].x - probe[i].x, moved[i].y - probe[i].y));
      subs = std::max(1, std::min(4, static_cast<int>(std::ceil(d / 5.0))));
      motion = d;
    }
    cv::Mat acc;
    cv::Matx33d h_mid;
    // Moving frames are blurred anyway: their sub-frame samples are drawn at half size.
    const bool half = subs > 1;
    const cv::Size work = half ? cv::Size(fs.width / 2, fs.height / 2) : fs;
    const cv::Matx33d to_work =
        half ? cv::Matx33d(0.5 * work.width / (0.5 * fs.width), 0, -0.25, 0,
                           0.5 * work.height / (0.5 * fs.height), -0.25, 0, 0, 1)
             : cv::Matx33d::eye();
    for (int j = 0; j < subs; ++j) {
      const double ts = subs == 1 ? t : t - 0.5 * e + e * (j + 0.5) / subs;
      const cv::Matx33d h = plane_to_frame(plan.trajectory.at(ts), fs);
      if (j == subs / 2) h_mid = h;
      cv::Mat img = compose(scene, to_work * h, work);
      draw_dynamic(img, to_work * h, plan, ts);
      if (subs == 1) {
        img.convertTo(acc, CV_32FC3);
      } else if (j == 0) {
        img.convertTo(acc, CV_32FC3, 1.0 / subs);
      } else {
        cv::Mat f;
        img.convertTo(f, CV_32FC3, 1.0 / subs);
        acc += f;
      }
    }
    if (half) {
      // Smooth the steps between the sub-frame copies (their spacing, at half size).
      const double spacing = 0.5 * motion / subs;
      if (spacing > 1.0) cv::GaussianBlur(acc, acc, cv::Size(0, 0), 0.5 * spacing);
      cv::Mat full;
      cv::resize(acc, full, fs, 0, 0, cv::INTER_LINEAR);
      acc = full;
    }
    const CameraPose pose = plan.trajectory.at(t);
    const cv::Matx33d hinv = h_mid.inv();
    if (!plan.shadows.empty()) {
      std::vector<std::vector<cv::Point2d>> shapes;
      for (const auto& s : plan.shadows)
        shapes.push_back(s.at(t));
      const cv::Mat tr = world_map(hinv, fs, 6, [&](const cv::Point2d& p) {
        double v = 1;
        for (std::size_t i = 0; i < shapes.size(); ++i)
          v *= plan.shadows[i].transmission(shapes[i], p);
        return v;
      });
      cv::Mat tr3;
      cv::merge(std::vector<cv::Mat>{tr, tr, tr}, tr3);
      cv::multiply(acc, tr3, acc);
    }
    double exposure = plan.exposure0;
    for (const auto& d : plan.exposure_drift)
      exposure *= 1.0 + d.at(t);
    const double light = plan.low_light.light(t);
    cv::multiply(acc, lens, acc, exposure * light);
    if (!plan.highlights.empty()) {
      const cv::Point2d off = aim_offset(plan, pose);
      double haze = 0;
      for (const auto& hl : plan.highlights)
        haze += hl.haze * hl.level(t);
      // Reflections live on the glass: evaluate only around the projected dial.
      const auto glass = project(h_mid, plan.dial.outline(24));
      double gx0 = 1e300, gy0 = 1e300, gx1 = -1e300, gy1 = -1e300;
      for (const auto& q : glass)
        gx0 = std::min(gx0, q.x), gy0 = std::min(gy0, q.y), gx1 = std::max(gx1, q.x),
        gy1 = std::max(gy1, q.y);
      const cv::Rect roi =
          cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(-1.0, gx0))),
                             static_cast<int>(std::floor(std::max(-1.0, gy0)))),
                   cv::Point(static_cast<int>(std::ceil(std::min(1e5, gx1))) + 1,
                             static_cast<int>(std::ceil(std::min(1e5, gy1))) + 1)) &
          cv::Rect(0, 0, fs.width, fs.height);
      if (roi.width > 2 && roi.height > 2) {
        const cv::Matx33d roi_inv = hinv * cv::Matx33d(1, 0, roi.x, 0, 1, roi.y, 0, 0, 1);
        const cv::Mat add = world_map(roi_inv, roi.size(), 3, [&](const cv::Point2d& p) {
          double v = 0;
          for (const auto& hl : plan.highlights)
            v += hl.value(p, t, off);
          return 255.0 * v;
        });
        cv::Mat add3;
        cv::merge(std::vector<cv::Mat>{add, add, add}, add3);
        cv::Mat dst = acc(roi);
        dst += add3;
      }
      if (haze > 0) acc += cv::Scalar::all(255.0 * haze);
    }
    if (light < 0.999) {
      // Dim light: colour fades a little.
      cv::Mat grey;
      cv::cvtColor(acc, grey, cv::COLOR_BGR2GRAY);
      cv::Mat grey3;
      cv::merge(std::vector<cv::Mat>{grey, grey, grey}, grey3);
      cv::addWeighted(acc, 1.0 - 0.35 * (1 - light), grey3, 0.35 * (1 - light), 0, acc);
    }
    const double af = focus_sigma_px(plan, t, fs.height);
    const double blur = plan.blur.sigma_px(t, fs.height);
    if (plan.blur.kind == BlurModel::kMotion) {
      apply_blur(acc, BlurModel::kMotion, blur, plan.blur.angle);
      apply_blur(acc, BlurModel::kDefocus, af, 0);
    } else {
      apply_blur(acc, BlurModel::kDefocus, std::sqrt(blur * blur + af * af), 0);
    }
    // Noise: read noise (amplified when the light is low) plus shot noise growing with level.
    const double gain = 1.0 / std::sqrt(light);
    const cv::Rect r0(rng.integer(0, pad - 1), rng.integer(0, pad - 1), fs.width, fs.height);
    const cv::Rect r1(rng.integer(0, pad - 1), rng.integer(0, pad - 1), fs.width, fs.height);
    const float w0 = static_cast<float>(rng.uniform(0.3, 0.95));
    const float w1 = std::sqrt(1.0f - w0 * w0);
    const float read = static_cast<float>(plan.read_noise * gain * hs);
    const float shot = static_cast<float>(plan.shot_noise);
    // One pass: value + (read + shot * value) * noise, rounded and clamped to 8 bits.
    cv::Mat out(fs, CV_8UC3);
    for (int y = 0; y < fs.height; ++y) {
      const float* a = acc.ptr<float>(y);
      const float* n0 = bank[0].ptr<float>(y + r0.y) + 3 * r0.x;
      const float* n1 = bank[1].ptr<float>(y + r1.y) + 3 * r1.x;
      uchar* o = out.ptr<uchar>(y);
      for (int x = 0; x < 3 * fs.width; ++x) {
        const float v = a[x] + (read + shot * a[x]) * (w0 * n0[x] + w1 * n1[x]);
        o[x] = static_cast<uchar>(v <= 0.0f ? 0.0f : (v >= 255.0f ? 255.0f : v + 0.5f));
      }
    }
    if (plan.jpeg_quality > 0) {
      cv::imencode(".jpg", out, buffer, jpeg);
      out = cv::imdecode(buffer, cv::IMREAD_COLOR);
    }
    frames.push_back(out);
  }
  return frames;
}

}  // namespace

RenderedVideo render_video(const VideoSpec& spec, const RenderOptions& options,
                           const PhotoLibrary* photos, bool pixels) {
  const bool photos_available = photos != nullptr && !photos->photos.empty();
  std::string last_reason = "no feasible draw";
  int label_redraws = 0;
  for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
    // An oblique view of a flat photo would skew the photo's own 3-D content: wide_angle is
    // always procedural.
    const bool use_photo = spec.photo_backed && spec.scenario != Scenario::kWideAngle &&
                           photos_available && attempt < kPhotoAttempts;
    if (spec.photo_backed && spec.scenario != Scenario::kWideAngle && photos_available &&
        attempt == kPhotoAttempts) {
      spdlog::debug("{}: no photo fits {} after {} draws; using a procedural scene", spec.id,
                    to_string(spec.scenario), kPhotoAttempts);
    }
    Rng rng(mix_seed(spec.seed, static_cast<std::uint64_t>(attempt)));
    std::optional<Plan> plan = make_plan(spec, options, photos, rng, use_photo, &last_reason);
    if (!plan) {
      spdlog::debug("{} draw {}: {}", spec.id, attempt, last_reason);
      continue;
    }
    RenderedVideo video;
    video.truth = all_truth(*plan, options);
    std::string why;
    if (!scenario_holds(video.truth, spec.scenario, options.onset, options.frame, &why)) {
      last_reason = why;
      spdlog::debug("{} draw {} ({}): {}", spec.id, attempt, plan->photo ? "photo" : "procedural",
                    why);
      continue;
    }
    video.onset_frame = onset_frame(video.truth, spec.scenario, options.onset, options.frame);
    video.onset_s = video.onset_frame / options.fps;
    video.photo = plan->photo;
    video.attempts = attempt + 1;
    video.scene = plan->photo ? photos->photos[static_cast<std::size_t>(plan->photo_index)].file
                              : "procedural:" + plan->procedural.wall_name;
    if (pixels) {
      Scene scene;
      if (plan->photo) {
        const PhotoDial& p = photos->photos[static_cast<std::size_t>(plan->photo_index)];
        scene = photo_scene(p, load_photo(p));
      } else {
        const double fine_ppu = fine_resolution(options, plan->dial.major());
        scene = paint_procedural_scene(
            plan->procedural, plan->view_bounds, fine_ppu, plan->coarse_factor,
            mix_seed(spec.seed, 1000 + static_cast<std::uint64_t>(attempt)));
      }
      video.frames = render_frames(*plan, scene, options,
                                   mix_seed(spec.seed, 2000 + static_cast<std::uint64_t>(attempt)));
      const ReadabilityOptions& ro = options.readability;
      const int first = readability_window_start(static_cast<int>(video.frames.size()),
                                                 video.onset_frame, options.fps, ro);
      video.readability = measure_readability(video.frames, video.truth, first, ro);
      if (ro.enforce && !label_agrees(class_of(spec.scenario), video.readability, ro)) {
        ++label_redraws;
        last_reason = "reads " + std::to_string(video.readability.correct) + " of " +
                      std::to_string(video.readability.frames) + " final frames right";
        spdlog::debug("{} draw {} ({}): {}", spec.id, attempt, video.scene, last_reason);
        continue;
      }
      video.label_redraws = label_redraws;
    }
    return video;
  }
  throw RuntimeError(spec.id + ": could not draw a " + to_string(spec.scenario) +
                     " video of severity " + std::to_string(spec.severity) + " in " +
                     std::to_string(kMaxAttempts) + " tries (last: " + last_reason + ")");
}

}  // namespace wmfc::synth

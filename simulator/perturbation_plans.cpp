#include "simulator/perturbation_plans.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "simulator/gauge.h"
#include "simulator/painter.h"
#include "simulator/truth.h"

namespace wmfc::synth {

namespace {

// Share of `samples` inside `poly`, [0, 1].
double coverage(const std::vector<cv::Point2d>& poly, const std::vector<cv::Point2d>& samples) {
  return share_inside({poly}, samples);
}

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

}  // namespace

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

}  // namespace wmfc::synth

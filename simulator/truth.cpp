#include "simulator/truth.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "simulator/camera.h"
#include "simulator/gauge.h"
#include "simulator/perturbations.h"
#include "reading/reader.h"

namespace wmfc::synth {

double stops_strength(double transmission) {
  return -std::log(std::max(transmission, 1e-4)) / kStopsFull;
}

namespace {

double view_angle_deg(const Plan& plan, double t) {
  const double a = std::abs(plan.trajectory.orbit_angle(t));
  if (!plan.photo) return a / kDeg;
  return std::acos(std::cos(plan.base_angle_deg * kDeg) * std::cos(a)) / kDeg;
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
  return std::clamp(strength, 0.0, 1.0);
}

}  // namespace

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
  std::vector<std::vector<cv::Point2d>> shapes;
  for (const auto& oc : plan.occluders)
    shapes.push_back(oc.at(t));
  f.occluded_fraction = share_inside(shapes, plan.samples);
  if (plan.procedural.layout && !plan.photo && !shapes.empty()) {
    const auto axis = needle_axis(plan.procedural.gauge, plan.dial.center, reading_at(plan, t), 24);
    f.needle_occluded_fraction = share_inside(shapes, axis);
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

}  // namespace wmfc::synth

#include "simulator/plan.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "simulator/scenario_plans.h"
#include "simulator/site.h"

namespace wmfc::synth {

double reading_at(const Plan& plan, double t) {
  double v = plan.reading;
  for (const auto& s : plan.flicker)
    v += s.at(t);
  return std::max(0.0, std::min(1.0, v));
}

cv::Point2d aim_offset(const Plan& plan, const CameraPose& pose) {
  return {pose.pan - plan.final_aim.x, pose.tilt - plan.final_aim.y};
}

double focus_sigma_px(const Plan& plan, double t, int height) {
  const double dt = 0.05;
  const double f0 = plan.trajectory.at(t - dt).focal, f1 = plan.trajectory.at(t + dt).focal;
  return plan.af_gain * std::abs(std::log(f1 / f0)) / (2 * dt) * height / 360.0;
}

double fine_resolution(const RenderOptions& o, double dial_radius) {
  return 0.45 * o.frame.height / dial_radius;
}

namespace {

constexpr double kPhotoMargin = 3.0;       // photo pixels kept clear at the photo's border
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

// Where the ground truth measures the dial: the centres of a 24 x 24 grid that fall inside it.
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

// Photo-backed camera: where the photo was taken from (world), for a pinhole of focal
// 0.72 x long side (about a 69 degree phone camera).
cv::Vec3d photo_camera(const PhotoDial& p) {
  const double focal = 0.72 * std::max(p.size.width, p.size.height);
  return {0.5 * (p.size.width - 1) - p.dial.center.x, 0.5 * (p.size.height - 1) - p.dial.center.y,
          -focal};
}

// The plan on photo `index` of the library, the camera where the photo was taken from.
void set_photo_scene(const PhotoLibrary& photos, int index, Plan* plan, OperatorRequest* req) {
  plan->photo = true;
  plan->photo_index = index;
  const PhotoDial& photo = photos.photos[static_cast<std::size_t>(plan->photo_index)];
  plan->dial = photo.dial;
  plan->dial.center = {0, 0};
  plan->base_angle_deg = photo.view_angle_deg;
  plan->photo_needle_deg = photo.needle_angle_deg;
  req->offset0 = photo_camera(photo);
  // Orbit about the dial's minor axis, orthogonal to the tilt the photo already has.
  const bool x_minor = photo.dial.rx < photo.dial.ry;
  const double a = photo.dial.angle + (x_minor ? 0.0 : M_PI / 2);
  req->orbit_axis = {std::cos(a), std::sin(a), 0};
}

// A photo that can show the scenario, drawn from the library, with the camera where the photo
// was taken from. False (with `why`) when no photo suits.
bool plan_photo_scene(const VideoSpec& spec, const RenderOptions& o, const PhotoLibrary& photos,
                      Rng& rng, Plan* plan, OperatorRequest* req, std::string* why) {
  std::vector<int> ok;
  for (std::size_t i = 0; i < photos.photos.size(); ++i) {
    if (photo_suits(photos.photos[i], spec.scenario, o)) ok.push_back(static_cast<int>(i));
  }
  if (ok.empty()) {
    *why = "no photo suits the scenario";
    return false;
  }
  set_photo_scene(photos, rng.pick(ok), plan, req);
  return true;
}

// A station's photo (site.h), which must suit the scenario.
bool plan_station_photo(const VideoSpec& spec, const RenderOptions& o, const PhotoLibrary& photos,
                        Plan* plan, OperatorRequest* req, std::string* why) {
  const Station& st = *spec.station;
  if (st.photo_index < 0 || st.photo_index >= static_cast<int>(photos.photos.size()) ||
      photos.photos[static_cast<std::size_t>(st.photo_index)].file != st.photo_file) {
    throw RuntimeError(spec.id + ": station " + st.id + "'s photo " + st.photo_file +
                       " is not in the photo library it was made with");
  }
  if (!photo_suits(photos.photos[static_cast<std::size_t>(st.photo_index)], spec.scenario, o)) {
    *why = "station " + st.id + "'s photo does not suit " + to_string(spec.scenario);
    return false;
  }
  set_photo_scene(photos, st.photo_index, plan, req);
  return true;
}

// A procedural wall with a dial of radius 40-80 mm, the camera 1.2-4 m in front of it.
void plan_procedural_scene(Rng& rng, Plan* plan, OperatorRequest* req) {
  const double radius = rng.uniform(40, 80);
  Rng scene_rng = rng.fork(2);
  plan->procedural = random_procedural_scene(scene_rng, radius);
  plan->dial.rx = plan->dial.ry = radius;
  plan->reading = rng.uniform(0.05, 0.95);
  req->offset0 = {0, 0, -rng.uniform(1200, 4000)};
  const double psi = rng.normal(0, 0.35);
  req->orbit_axis = {std::sin(psi), std::cos(psi), 0};
}

// A station's procedural scene: its wall, mount and gauge as they are, under this inspection's
// light; this inspection's needle reading; the robot at the station's waypoint, as closely as a
// legged robot's localisation repeats it (sd 3 % of the stand-off, at most 8 %).
void plan_station_procedural(Rng& rng, const Station& st, Plan* plan, OperatorRequest* req) {
  Rng light_rng = rng.fork(3);
  plan->procedural = relit(st.scene, light_rng);
  plan->dial.rx = plan->dial.ry = st.dial_radius_mm;
  plan->reading = rng.uniform(0.05, 0.95);
  const double jitter = std::max(-0.08, std::min(0.08, rng.normal(0, 0.03)));
  req->offset0 = {0, 0, -st.standoff_mm * (1 + jitter)};
  req->orbit_axis = {std::sin(st.path_angle), std::cos(st.path_angle), 0};
}

// Robot base: where it is at the start and the end (orbit angles). Photos other than wide_angle
// keep the view they were taken from.
bool plan_orbit(Rng& rng, const VideoSpec& spec, const RenderOptions& o, const Plan& plan,
                OperatorRequest* req, std::string* why) {
  if (spec.scenario == Scenario::kWideAngle) return wide_angle_orbit(rng, spec, o, plan, req, why);
  if (!plan.photo) {
    const double straight_max = (o.onset.success_max_angle_deg - 3) * kDeg;
    req->orbit1 = std::max(-straight_max, std::min(straight_max, rng.normal(0, 10 * kDeg)));
    req->orbit0 = rng.chance(0.5)
                      ? req->orbit1
                      : std::max(-straight_max, std::min(straight_max, rng.normal(0, 12 * kDeg)));
  }
  return true;
}

// The operator on a photo: the dial's size at the start and the end, and a start aim at a
// random part of the photo (out_of_view: from the roomier side, so the end stop leaves the
// view inside the photo). Sets the plan's trajectory; `req` and `error0` keep what was asked,
// so that a calmer operator can be redrawn (fit_view).
bool plan_photo_approach(Rng& rng, const VideoSpec& spec, const RenderOptions& o,
                         const PhotoDial& photo, Plan* plan, OperatorRequest* req,
                         cv::Point2d* error0, std::string* why) {
  const double aspect = static_cast<double>(o.frame.width) / o.frame.height;
  const double r = plan->dial.major();
  const cv::Point2d g = photo.dial.center;
  const double w = photo.size.width, h = photo.size.height, m = kPhotoMargin + 4;
  const double start_min = std::max(aspect * r / (w - 2 * m), r / (h - 2 * m)) * 1.12;
  const bool needs_centre = spec.scenario != Scenario::kOutOfView;
  const double end_min =
      needs_centre ? photo_end_size_min(photo, o.frame) : std::max(0.2, 1.15 * start_min);
  if (end_min > kPhotoEndSizeMax) {
    *why = "dial too large or too near the photo's edge";
    return false;
  }
  req->end_size = rng.uniform(end_min, kPhotoEndSizeMax);
  if (start_min >= req->end_size) {
    *why = "no room to zoom in the photo";
    return false;
  }
  req->start_size = rng.uniform(start_min, start_min + 0.5 * (req->end_size - start_min));
  // Start by looking at a random part of the photo.
  // Half the start view in photo pixels, with room for roll and perspective.
  const double hw = 1.08 * aspect * r / (2 * req->start_size),
               hh = 1.08 * r / (2 * req->start_size);
  if (w - 2 * m - 2 * hw <= 0 || h - 2 * m - 2 * hh <= 0) {
    *why = "no room to zoom in the photo";
    return false;
  }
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
  const cv::Vec3d cam = req->offset0;
  double pan_dial = 0, tilt_dial = 0, pan_start = 0, tilt_start = 0;
  aim_at(cam, {0, 0, 0}, &pan_dial, &tilt_dial);
  aim_at(cam, {x - g.x, y - g.y, 0}, &pan_start, &tilt_start);
  if (spec.scenario == Scenario::kOutOfView) req->calm = 0.5;
  plan->trajectory = operator_trajectory(rng, *req);
  const cv::Point2d e0(pan_start - pan_dial, tilt_start - tilt_dial);
  plan->trajectory.moves.front().delta -= e0 - plan->trajectory.error0;
  plan->trajectory.error0 = e0;
  *error0 = e0;
  return true;
}

// The operator on a procedural wall: the dial ends at 20-40 % of the frame height, starting
// 2.5-7 times smaller (at least 3.5 %).
void plan_procedural_approach(Rng& rng, Plan* plan, OperatorRequest* req) {
  req->end_size = rng.uniform(0.2, 0.4);
  req->start_size = std::max(0.035, req->end_size / rng.uniform(2.5, 7.0));
  req->start_offset = rng.uniform(0.6, 1.6);
  plan->trajectory = operator_trajectory(rng, *req);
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

// The camera must see the plane (and, for photos, stay inside the photo: a calmer operator,
// with less overshoot and shake, is tried before giving up on the draw). Procedural scenes get
// the wall area any frame sees and the coarse layer's resolution.
bool fit_view(Rng& rng, const VideoSpec& spec, const RenderOptions& o, const PhotoLibrary* photos,
              OperatorRequest photo_request, const cv::Point2d& photo_error0, Plan* plan,
              std::string* why) {
  const double T = o.duration_s;
  cv::Rect2d bounds;
  bool fits = footprints_ok(*plan, o, photos, &bounds);
  for (double calm : {0.5, 0.2}) {
    if (fits || !plan->photo || spec.scenario == Scenario::kOutOfView) break;
    Rng calm_rng = rng.fork(static_cast<std::uint64_t>(calm * 100));
    photo_request.calm = calm;
    const Trajectory previous = plan->trajectory;
    plan->trajectory = operator_trajectory(calm_rng, photo_request);
    plan->trajectory.moves.front().delta -= photo_error0 - plan->trajectory.error0;
    plan->trajectory.error0 = photo_error0;
    fits = footprints_ok(*plan, o, photos, &bounds);
    if (!fits) plan->trajectory = previous;
    const CameraPose end = plan->trajectory.at(T);
    plan->final_aim = {end.pan, end.tilt};
  }
  if (!fits) {
    *why = plan->photo ? "view leaves the photo" : "view reaches the wall's horizon";
    return false;
  }
  if (!plan->photo) {
    const double fine_ppu = fine_resolution(o, plan->dial.major());
    const double cap = 7.0e6 * (o.frame.height / 360.0) * (o.frame.height / 360.0);
    const double margin = 0.03 * std::max(bounds.width, bounds.height);
    bounds = cv::Rect2d(bounds.x - margin, bounds.y - margin, bounds.width + 2 * margin,
                        bounds.height + 2 * margin);
    plan->coarse_factor = 4;
    if (bounds.area() * std::pow(fine_ppu / 4, 2) > cap) plan->coarse_factor = 8;
    if (bounds.area() * std::pow(fine_ppu / plan->coarse_factor, 2) > cap) {
      *why = "view covers too much wall";
      return false;
    }
    plan->view_bounds = bounds;
  }
  return true;
}

}  // namespace

bool photo_suits(const PhotoDial& p, Scenario scenario, const RenderOptions& o) {
  const OnsetRules& rules = o.onset;
  const bool success_like =
      scenario == Scenario::kSuccess || class_of(scenario) == VideoClass::kOod;
  const double aspect = static_cast<double>(o.frame.width) / o.frame.height;
  const bool straight_enough = p.view_angle_deg <= rules.success_max_angle_deg - 2;
  if (success_like && !straight_enough) return false;
  // A success must be checked as readable, which needs the photo's reference reading.
  if (success_like && std::isnan(p.needle_angle_deg)) return false;
  // Every scenario but out_of_view ends centred on the dial: the photo must have room.
  if (scenario != Scenario::kOutOfView &&
      photo_end_size_min(p, o.frame) > 0.97 * kPhotoEndSizeMax) {
    return false;
  }
  // out_of_view needs room to zoom in on a dial that ends at the frame's edge.
  const double whole =
      std::max(aspect * p.dial.major() / p.size.width, p.dial.major() / p.size.height);
  if (scenario == Scenario::kOutOfView && 1.3 * whole > 0.4) return false;
  return true;
}

// The draws come in a fixed order, each step from its own stream where it has one (fork), so
// that what a seed means stays put when one step changes.
std::optional<Plan> make_plan(const VideoSpec& spec, const RenderOptions& o,
                              const PhotoLibrary* photos, Rng& rng, bool use_photo,
                              std::string* why) {
  Plan plan;
  plan.scenario = spec.scenario;
  const double T = o.duration_s;

  OperatorRequest req;
  req.frame = o.frame;
  req.duration = T;
  if (spec.station && spec.station->photo()) {
    if (!plan_station_photo(spec, o, *photos, &plan, &req, why)) return std::nullopt;
  } else if (spec.station) {
    plan_station_procedural(rng, *spec.station, &plan, &req);
  } else if (use_photo) {
    if (!plan_photo_scene(spec, o, *photos, rng, &plan, &req, why)) return std::nullopt;
  } else {
    plan_procedural_scene(rng, &plan, &req);
  }
  req.dial_radius = plan.dial.major();
  plan.samples = dial_samples(plan.dial);
  plan.outline = plan.dial.outline(64);

  if (!plan_orbit(rng, spec, o, plan, &req, why)) return std::nullopt;
  cv::Point2d photo_error0;
  if (plan.photo) {
    const PhotoDial& photo = photos->photos[static_cast<std::size_t>(plan.photo_index)];
    if (!plan_photo_approach(rng, spec, o, photo, &plan, &req, &photo_error0, why))
      return std::nullopt;
  } else {
    plan_procedural_approach(rng, &plan, &req);
  }
  const CameraPose end_pose = plan.trajectory.at(T);
  plan.final_aim = {end_pose.pan, end_pose.tilt};

  Rng nrng = rng.fork(7);
  add_nuisances(nrng, spec, o, &plan);
  Rng srng = rng.fork(11);
  if (!add_scenario(srng, spec, o, &plan, why)) return std::nullopt;
  Rng mrng = rng.fork(13);
  if (!add_mild_condition(mrng, spec, o, &plan, why)) return std::nullopt;

  if (!fit_view(rng, spec, o, photos, req, photo_error0, &plan, why)) return std::nullopt;
  return plan;
}

}  // namespace wmfc::synth

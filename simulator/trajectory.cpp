#include "simulator/trajectory.h"

#include <algorithm>
#include <cmath>

namespace wmfc::synth {

namespace {

// Rotation of v about the unit axis u by angle a (Rodrigues' formula).
cv::Vec3d rotate(const cv::Vec3d& v, const cv::Vec3d& u, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return v * c + u.cross(v) * s + u * (u.dot(v)) * (1 - c);
}

}  // namespace

double ease(double u) {
  if (u <= 0) return 0.0;
  if (u >= 1) return 1.0;
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

double Trajectory::orbit_angle(double t) const {
  const double span = std::max(1e-6, orbit_t1 - orbit_t0);
  return orbit0 + (orbit1 - orbit0) * ease((t - orbit_t0) / span);
}

cv::Vec3d Trajectory::position(double t) const {
  return target + rotate(offset0, orbit_axis, orbit_angle(t));
}

double Trajectory::raw_angle(int axis, double t) const {
  const cv::Vec3d c = position(t);
  double pan = 0, tilt = 0;
  aim_at(c, target, &pan, &tilt);
  cv::Point2d e = error0;
  for (const auto& m : moves)
    e += m.delta * ease((t - m.t0) / std::max(1e-6, m.duration));
  if (t > settle) e += drift * (t - settle);
  double log_f = log_focal0;
  for (const auto& z : zooms)
    log_f += z.delta * ease((t - z.t0) / std::max(1e-6, z.duration));
  const double hfov = hfov_for_focal(std::exp(log_f), frame.width);
  for (const auto& w : wobbles) {
    e.x += w.amp_pan * hfov * std::sin(2 * M_PI * w.freq * t + w.phase_pan);
    e.y += w.amp_tilt * hfov * std::sin(2 * M_PI * w.freq * t + w.phase_tilt);
  }
  for (const auto& s : shakes) {
    if (t < s.t0) continue;
    const double dt = t - s.t0;
    e += s.dir * (s.amp * std::exp(-dt / s.decay) * std::sin(2 * M_PI * s.freq * dt));
  }
  return axis == 0 ? pan + e.x : tilt + e.y;
}

CameraPose Trajectory::at(double t) const {
  CameraPose pose;
  pose.position = position(t);
  pose.pan = raw_angle(0, t);
  pose.tilt = raw_angle(1, t);
  double log_f = log_focal0;
  for (const auto& z : zooms)
    log_f += z.delta * ease((t - z.t0) / std::max(1e-6, z.duration));
  pose.focal = std::exp(log_f);
  pose.roll = roll0 + roll_amp * std::sin(2 * M_PI * roll_freq * t);
  if (limit_axis >= 0) {
    double& a = limit_axis == 0 ? pose.pan : pose.tilt;
    if (limit_side * (a - limit_value) < 0) a = limit_value;
    if (t >= limit_hit) {
      const double dt = t - limit_hit;
      a += limit_side * limit_bounce * std::exp(-dt / 0.12) * std::abs(std::sin(2 * M_PI * 4 * dt));
    }
  }
  return pose;
}

void Trajectory::set_limit(int axis, double value, double side, double bounce) {
  limit_axis = axis;
  limit_value = value;
  limit_side = side;
  limit_bounce = bounce;
  limit_hit = 1e9;
  for (int i = 0; i <= static_cast<int>(duration * 100); ++i) {
    const double t = i / 100.0;
    if (side * (raw_angle(axis, t) - value) <= 0) {
      limit_hit = t;
      break;
    }
  }
}

Trajectory operator_trajectory(Rng& rng, const OperatorRequest& q) {
  Trajectory tr;
  tr.frame = q.frame;
  tr.duration = q.duration;
  tr.offset0 = q.offset0;
  tr.orbit_axis = q.orbit_axis;
  tr.orbit0 = q.orbit0;
  tr.orbit1 = q.orbit1;
  const double T = q.duration;
  tr.orbit_t0 = rng.uniform(0.0, 0.2) * T;
  tr.orbit_t1 = tr.orbit_t0 + rng.uniform(0.25, 0.55) * T;

  const double h = q.frame.height;
  const double dist0 = cv::norm(tr.position(0.0) - tr.target);
  const double dist1 = cv::norm(tr.position(T) - tr.target);
  const double f0 = q.start_size * h * dist0 / q.dial_radius;
  const double f1 = q.end_size * h * dist1 / q.dial_radius;
  tr.log_focal0 = std::log(f0);
  const double hfov0 = hfov_for_focal(f0, q.frame.width);
  const double hfov1 = hfov_for_focal(f1, q.frame.width);

  // Off-target start: mostly sideways (the frame is wider than tall).
  const double phi = rng.uniform(0, 2 * M_PI);
  const double m0 = rng.uniform(0.25, 1.0) * q.start_offset * hfov0;
  tr.error0 = m0 * cv::Point2d(std::cos(phi), 0.6 * std::sin(phi));

  // Operator speed: one factor stretches or compresses all the move durations.
  const double speed = rng.uniform(0.7, 1.4);
  double t = rng.uniform(0.0, 0.1) * T;  // reaction time
  const double d1 = rng.uniform(0.1, 0.22) * T / speed;
  const double calm = q.calm;
  const double overshoot = calm * (rng.chance(0.3) ? 0.0 : rng.uniform(0.03, 0.25));
  const cv::Point2d perp(-tr.error0.y, tr.error0.x);
  const cv::Point2d after1 = -overshoot * tr.error0 + calm * rng.normal(0, 0.06) * perp;
  tr.moves.push_back({t, d1, after1 - tr.error0});
  const double zoom_start = t + rng.uniform(0.3, 1.1) * d1;
  t += d1 + rng.uniform(0.02, 0.08) * T / speed;
  const double d2 = rng.uniform(0.05, 0.12) * T / speed;
  const cv::Point2d r1 =
      calm * cv::Point2d(rng.normal(0, 0.025) * hfov0, rng.normal(0, 0.02) * hfov0);
  tr.moves.push_back({t, d2, r1 - after1});
  double aim_done = t + d2;
  cv::Point2d error = r1;

  // Zoom, in one or two stages (a recentring move between them).
  const double total = std::log(f1) - std::log(f0);
  double tz = std::max(zoom_start, 0.0);
  if (rng.chance(0.35)) {
    const double part = rng.uniform(0.4, 0.75);
    const double dz1 = rng.uniform(0.1, 0.2) * T / speed;
    tr.zooms.push_back({tz, dz1, part * total});
    tz += dz1 + rng.uniform(0.03, 0.1) * T / speed;
    const double hfov_mid = hfov_for_focal(std::exp(std::log(f0) + part * total), q.frame.width);
    const cv::Point2d r_mid =
        calm * cv::Point2d(rng.normal(0, 0.015) * hfov_mid, rng.normal(0, 0.012) * hfov_mid);
    const double tm = std::max(tz - 0.02 * T, aim_done);
    tr.moves.push_back({tm, 0.06 * T / speed, r_mid - error});
    error = r_mid;
    aim_done = tm + 0.06 * T / speed;
    tz = std::max(tz, tm);
    const double dz2 = rng.uniform(0.08, 0.18) * T / speed;
    tr.zooms.push_back({tz, dz2, (1 - part) * total});
    tz += dz2;
  } else {
    const double dz = rng.uniform(0.15, 0.32) * T / speed;
    tr.zooms.push_back({tz, dz, total});
    tz += dz;
  }
  if (rng.chance(0.3)) {  // zooms a little too far and backs off
    const double extra = rng.uniform(0.03, 0.08);
    tr.zooms.back().delta += extra;
    tr.zooms.push_back({tz, 0.06 * T, -extra});
    tz += 0.06 * T;
  }
  // Final fine correction at full zoom.
  const double t3 = std::max(tz, aim_done) + rng.uniform(0.01, 0.05) * T;
  const double d3 = rng.uniform(0.04, 0.1) * T / speed;
  const cv::Point2d r2 =
      calm * cv::Point2d(rng.normal(0, 0.012) * hfov1, rng.normal(0, 0.01) * hfov1);
  tr.moves.push_back({t3, d3, r2 - error});
  tr.settle = t3 + d3;

  // Keep the whole approach inside the first 80 % of the video.
  const double limit = 0.8 * T;
  if (tr.settle > limit) {
    const double k = limit / tr.settle;
    for (auto& m : tr.moves)
      m.t0 *= k, m.duration *= k;
    for (auto& z : tr.zooms)
      z.t0 *= k, z.duration *= k;
    tr.settle = limit;
  }
  for (const auto& m : tr.moves) {
    const double mag = std::hypot(m.delta.x, m.delta.y);
    if (mag <= 0) continue;
    Shake s;
    s.t0 = m.t0 + m.duration;
    s.amp = calm * std::min(0.015 * hfov1 + 0.04 * mag, rng.uniform(0.02, 0.08) * mag);
    s.freq = rng.uniform(3.0, 7.0);
    s.decay = rng.uniform(0.08, 0.25);
    s.dir = m.delta / mag;
    tr.shakes.push_back(s);
  }
  tr.drift = cv::Point2d(rng.normal(0, 0.002), rng.normal(0, 0.0015)) * hfov1;
  const int n_wobble = 3;
  const double jitter = std::max(0.3, calm) * rng.uniform(0.0006, 0.0025);
  for (int i = 0; i < n_wobble; ++i) {
    Wobble w;
    w.freq = rng.uniform(0.2, 3.5);
    w.amp_pan = jitter * rng.uniform(0.3, 1.0);
    w.amp_tilt = jitter * rng.uniform(0.3, 1.0);
    w.phase_pan = rng.uniform(0, 2 * M_PI);
    w.phase_tilt = rng.uniform(0, 2 * M_PI);
    tr.wobbles.push_back(w);
  }
  tr.roll0 = rng.normal(0, 1.2) * M_PI / 180.0;
  tr.roll_amp = rng.uniform(0.0, 0.15) * M_PI / 180.0;
  tr.roll_freq = rng.uniform(0.1, 0.6);
  return tr;
}

}  // namespace wmfc::synth

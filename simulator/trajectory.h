// The PTZ operator: a camera trajectory that starts off-target and wide and is driven toward the
// gauge with eased moves (minimum-jerk profile), overshoot and correction, zoom in one or two
// stages, hand jitter, stop shakes, a slow drift while holding, and optionally a robot base
// that moves (orbits the dial) while the operator aims. A pan or tilt end stop can be set to
// model a PTZ that cannot reach the target (the out_of_view scenario).
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "simulator/camera.h"
#include "simulator/random.h"

namespace wmfc::synth {

// Minimum-jerk easing s(u) = 10u^3 - 15u^4 + 6u^5 on u in [0,1] (Flash & Hogan 1985), clamped.
double ease(double u);

struct AimMove {
  double t0 = 0, duration = 0;  // s
  cv::Point2d delta;            // change of the aim error (pan, tilt), rad
};
struct ZoomMove {
  double t0 = 0, duration = 0;
  double delta = 0;  // change of log focal length
};
struct Wobble {  // hand jitter: amplitude as a fraction of the current hfov
  double amp_pan = 0, amp_tilt = 0, freq = 1, phase_pan = 0, phase_tilt = 0;
};
struct Shake {  // damped oscillation after a stop (PTZ mechanics)
  double t0 = 0, amp = 0, freq = 5, decay = 0.15;  // amp in rad
  cv::Point2d dir{1, 0};
};

class Trajectory {
 public:
  CameraPose at(double t) const;
  // Camera centre at time t (robot base orbiting the dial about an in-plane axis).
  cv::Vec3d position(double t) const;
  // Orbit angle at time t (rad): the angle between the start offset and the current one.
  double orbit_angle(double t) const;
  bool at_limit(double t) const { return limit_axis >= 0 && t >= limit_hit; }
  // Sets an end stop on pan (axis 0) or tilt (axis 1): the angle stays on `side` (+1: >=,
  // -1: <=) of `value`. Finds when it is first reached (at 100 Hz) and adds a small bounce.
  void set_limit(int axis, double value, double side, double bounce);

  cv::Size frame;
  double duration = 10.0;
  cv::Vec3d target{0, 0, 0};      // world point the operator aims at (the dial centre)
  cv::Vec3d offset0{0, 0, -1};    // camera centre - target at the start
  cv::Vec3d orbit_axis{0, 1, 0};  // unit, in the plane Z = 0
  double orbit0 = 0, orbit1 = 0, orbit_t0 = 0, orbit_t1 = 1;
  cv::Point2d error0;  // initial aim error (pan, tilt), rad
  std::vector<AimMove> moves;
  double log_focal0 = 0;
  std::vector<ZoomMove> zooms;
  std::vector<Wobble> wobbles;
  std::vector<Shake> shakes;
  double roll0 = 0, roll_amp = 0, roll_freq = 0.3;
  cv::Point2d drift;  // rad/s after settling
  double settle = 0;  // end of the last move, s
  int limit_axis = -1;
  double limit_value = 0, limit_side = 1, limit_hit = 1e9, limit_bounce = 0;

 private:
  double raw_angle(int axis, double t) const;
};

// What the operator is asked to do.
struct OperatorRequest {
  cv::Size frame;
  double duration = 10.0;
  double dial_radius = 1.0;     // world units (major semi-axis)
  cv::Vec3d offset0{0, 0, -1};  // camera centre - dial centre at the start
  cv::Vec3d orbit_axis{0, 1, 0};
  double orbit0 = 0, orbit1 = 0;  // rad; equal → the robot base does not move
  double start_size = 0.06;       // dial radius / frame height at the start
  double end_size = 0.3;          // ... at the end
  double start_offset = 1.0;      // initial aim error, in start fields of view (upper bound)
  double calm = 1.0;              // scales overshoot, shakes, jitter and residual errors (photos)
};

Trajectory operator_trajectory(Rng& rng, const OperatorRequest& request);

}  // namespace wmfc::synth

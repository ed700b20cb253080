// What happens in front of, on, or to the picture of the gauge: occluders, cast shadows,
// specular glare, blur and low light. Each model gives its state at time t in world
// coordinates (for the ground truth) and draws itself into a frame (for the pixels), from the
// same numbers.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "simulator/camera.h"

namespace wmfc::synth {

// Ramp from 0 (before t0) to 1 (after t0 + duration), eased; duration 0 = a step at t0.
double ramp(double t, double t0, double duration);

// A flat object on (just in front of) the plane that slides in along `direction`.
struct Occluder {
  std::vector<cv::Point2d> shape;    // world, at its start position
  cv::Point2d direction{1, 0};       // unit
  double travel = 0;                 // world units moved by the end of the slide
  double t_in = 0, t_move = 0;       // the slide starts at t_in and lasts t_move (0: in place)
  double swing = 0, swing_freq = 0;  // rad, Hz: a hanging tag sways about its top
  cv::Scalar colour, edge_colour;
  bool string = false;  // a hanging tag: draw its string up from the top edge

  std::vector<cv::Point2d> at(double t) const;
};

// Soft cast shadow: transmission 1 - darkness * Phi(d / softness), d = signed distance inside.
struct ShadowCaster {
  std::vector<cv::Point2d> shape;
  cv::Point2d direction{1, 0};
  double travel = 0, t_in = 0, t_move = 0;
  double darkness = 0.5;  // fraction of light removed in the core of the shadow
  double softness = 5;    // world units

  std::vector<cv::Point2d> at(double t) const;
  double transmission(const std::vector<cv::Point2d>& shape_now, const cv::Point2d& p) const;
};

// Signed distance from p to a simple polygon's outline, > 0 inside.
double signed_distance(const std::vector<cv::Point2d>& polygon, const cv::Point2d& p);

// Share of `points` inside at least one of the simple `polygons` (even-odd rule), [0, 1]; 0 when
// there are no points. How much of the dial (its sample points) or of the needle is covered.
double share_inside(const std::vector<std::vector<cv::Point2d>>& polygons,
                    const std::vector<cv::Point2d>& points);

// Specular highlight on the dial glass: an elliptical Gaussian of added intensity (1 = white),
// confined to the glass, moving against the camera's aim (a reflection), plus a veiling haze
// over the whole frame.
struct Highlight {
  cv::Point2d centre;               // world, relative to the dial centre
  double a = 10, b = 5, angle = 0;  // world units, rad
  double peak = 0.1;                // added intensity at the centre once ramped in
  double haze = 0;                  // added to every pixel, fraction of peak
  double t_in = 0, t_ramp = 0;
  double parallax = 0;  // world units per rad of aim offset
  Ellipse glass;        // where the reflection can be

  // Caches the trigonometry of `angle` and `glass`; call after setting them.
  void prepare();
  // Added intensity at world point p, given how far the aim is from its final direction.
  double value(const cv::Point2d& p, double t, const cv::Point2d& aim_offset) const;

 private:
  double ca_ = 1, sa_ = 0, cg_ = 1, sg_ = 0;

 public:
  double level(double t) const { return peak * ramp(t, t_in, t_ramp); }
};

struct BlurModel {
  enum Kind { kNone, kDefocus, kMotion } kind = kNone;
  double sigma = 0;  // final effective sigma, fraction of frame height
  double angle = 0;  // motion blur direction, rad
  double t_in = 0, t_ramp = 0;
  double hunt_amp = 0, hunt_freq = 1;  // focus hunting / vibration modulation

  // Effective Gaussian sigma (frame pixels) at time t; a box of length L counts as L/sqrt(12).
  double sigma_px(double t, int frame_height) const;
};

struct LowLight {
  double level = 1.0;  // light remaining once dimmed, (0, 1]
  double t_in = 0, t_ramp = 0;
  double light(double t) const { return 1.0 - (1.0 - level) * ramp(t, t_in, t_ramp); }
};

// Applies a blur of `sigma_px` (defocus: Gaussian; motion: a line kernel at `angle`) in place.
void apply_blur(cv::Mat& image, BlurModel::Kind kind, double sigma_px, double angle);

}  // namespace wmfc::synth

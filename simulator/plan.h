// One video's plan: everything drawn from its seed before any ground truth or pixel (the scene,
// the operator's trajectory, the scenario's perturbation and the nuisances every video has), and
// the plan's state at time t that the ground truth (truth.h) and the frames (frames.h) share.
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "simulator/camera.h"
#include "simulator/perturbations.h"
#include "simulator/photos.h"
#include "simulator/random.h"
#include "simulator/renderer.h"
#include "simulator/scene.h"
#include "simulator/trajectory.h"

namespace wmfc::synth {

constexpr double kDeg = M_PI / 180.0;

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

// Needle position at time t (s), fraction of the scale in [0, 1]: the reading plus its flicker.
double reading_at(const Plan& plan, double t);

// How far the aim of `pose` is from the final aim (pan, tilt; rad): what moves a reflection.
cv::Point2d aim_offset(const Plan& plan, const CameraPose& pose);

// Blur from focus breathing while zooming at time t: Gaussian sigma in pixels of a frame
// `height` pixels high.
double focus_sigma_px(const Plan& plan, double t, int height);

// Pixels per world unit of a procedural scene's fine layer: the dial's radius at 45 % of the
// frame height, a little more than the closest zoom the operator uses.
double fine_resolution(const RenderOptions& options, double dial_radius);

// Whether photo `p` can show `scenario`: success-type videos (success and OOD) need a dial seen
// at most success_max_angle_deg - 2 and a needle the reader reads on the clean photo; every
// scenario but out_of_view needs room for a centred view at the closest zoom; out_of_view
// needs room to zoom in on a dial cut by the frame's edge.
bool photo_suits(const PhotoDial& p, Scenario scenario, const RenderOptions& options);

// Draws a plan for `spec` from `rng`: on its station's scene when it has one (site.h; a photo
// station's photo is an index into `photos`), else on a photo of `photos` when `use_photo` (the
// library is then non-empty), else on a procedural scene. Empty, with `why`, when the draw cannot
// show the scenario (the caller redraws from another seed); the plan's ground truth is not checked
// here.
std::optional<Plan> make_plan(const VideoSpec& spec, const RenderOptions& options,
                              const PhotoLibrary* photos, Rng& rng, bool use_photo,
                              std::string* why);

}  // namespace wmfc::synth

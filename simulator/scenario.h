// Scenarios, their per-frame ground truth and the rules that turn the ground truth into the
// manifest's `onset_s` (docs/simulator.md states them in words).
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <vector>

#include "core/manifest.h"
#include "reading/dial.h"

namespace wmfc::synth {

enum class Scenario {
  kSuccess,
  kOutOfView,  // known failure: the PTZ stops at an end stop, the dial stays cut off
  kOcclusion,  // known failure: something covers the dial or the needle
  kWideAngle,  // known failure: oblique view
  kShadow,     // OOD on a successful trajectory
  kGlare,
  kBlur,
  kLowLight,
};

const char* to_string(Scenario s);
std::optional<Scenario> parse_scenario(const std::string& text);
VideoClass class_of(Scenario s);
const std::vector<std::string>& failure_scenario_names();
const std::vector<std::string>& ood_scenario_names();

// Thresholds of the onset rules. Sizes and distances are fractions of the frame height.
struct OnsetRules {
  double central_fraction = 0.15;         // success: dial centre within this of the frame centre
  double readable_size = 0.15;            // success: projected dial radius at least this
  double edge_margin = 0.02;              // success: whole dial inside the frame with this margin
  double success_max_angle_deg = 35;      // success-type videos never exceed this view angle
  double hidden_fraction = 0.10;          // out_of_view: more than this of the dial outside
  double occluded_fraction = 0.20;        // occlusion: at least this of the dial covered ...
  double needle_occluded_fraction = 0.5;  // ... or at least this of the needle
  double wide_angle_deg = 45;             // wide_angle: view angle at least this
  double ood_strength = 0.6;              // OOD: perturbation strength at least this
  double judge_visible = 0.5;             // dial fraction in view needed to judge it at all
};

// Ground truth of one frame, computed from the scene geometry and the perturbation models
// (not from pixels).
struct FrameTruth {
  double t = 0;                         // s
  double visible_fraction = 0;          // of the dial area inside the frame, [0,1]
  double occluded_fraction = 0;         // of the dial area covered by occluders, [0,1]
  double needle_occluded_fraction = 0;  // of the needle (procedural gauges; 0 for photos)
  double view_angle_deg = 0;            // between the dial's normal and the line of sight
  double perturbation = 0;              // strongest OOD-type perturbation strength, [0,1]
  cv::Point2d dial_center;              // frame pixels
  double dial_radius = 0;               // frame pixels, largest semi-axis of the projected dial
  bool dial_inside = false;             // whole dial inside the frame with the edge margin
  bool at_limit = false;                // the PTZ sits at an end stop
  // What a gauge reader needs to be checked against (reading/reader.h conventions):
  reading::Ellipse outline;  // the dial outline's projection, fitted by an ellipse (frame pixels)
  // True needle direction, rectified image angle in degrees; NaN when unknown (a photo whose
  // clean image the reader cannot read, so it has no reference).
  double needle_angle_deg = 0;
  double scale_sweep_deg = 270;  // the gauge's scale (photos: 270, an assumed typical sweep)
};

// Does frame truth `f` show a centred, readable, unobstructed gauge?
bool success_view(const FrameTruth& f, const OnsetRules& rules, cv::Size frame);

// First frame at which an observer can tell the scenario (the rules of docs/simulator.md);
// -1 when never. `onset_s` = frame / fps.
int onset_frame(const std::vector<FrameTruth>& truth, Scenario scenario, const OnsetRules& rules,
                cv::Size frame);

// Whether a video's ground truth shows its scenario and nothing else (checked on the final
// frame and over the whole video); on false, `why` says what is missing.
bool scenario_holds(const std::vector<FrameTruth>& truth, Scenario scenario,
                    const OnsetRules& rules, cv::Size frame, std::string* why = nullptr);

}  // namespace wmfc::synth

// A classical analog-gauge reader: given a frame and the dial's outline (or none, then it finds
// the dial), it locates the needle, returns its angle, the value on the scale when the scale is
// known, and a confidence, and refuses when the gauge cannot be read.
//
// Method (docs/reader.md): the dial is rectified to a circle by the inverse of the outline's
// symmetric map (Ellipse::circle_to_outline). On rings between 25 % and 55 % of the dial radius
// (inside the ticks and numerals, outside the hub) the grey level is sampled every 0.5°, and each
// sample is compared with the median of its ring over ±20° (the local face, so shadows and
// coloured bands cancel). A needle is the angle where most rings differ from the face in the
// same direction: the score of an angle is the median over rings of that difference (dark and
// bright needles separately), so text, ticks and a drag pointer that cover part of the rays
// count little. The best peak, refined by a parabola, is the reading.
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <string>

#include "reading/dial.h"

namespace wmfc::reading {

// A gauge's scale in the rectified image: angles in degrees, image convention (0° = +x, growing
// toward +y, i.e. clockwise on screen), the value at the start of the scale and at its end.
struct GaugeScale {
  double start_deg = 0.0;    // angle of `min_value`
  double sweep_deg = 270.0;  // clockwise extent of the scale, (0, 360]
  double min_value = 0.0;
  double max_value = 1.0;
};

struct ReaderOptions {
  double max_view_angle_deg = 45.0;  // refuse dials seen more obliquely (acos(minor / major))
  double min_radius_px = 16.0;       // refuse dials smaller than this (major semi-axis)
  double edge_margin_px = 2.0;       // the whole outline must lie this far inside the frame
  double min_contrast = 10.0;        // needle against face, grey levels (0-255)
  double min_snr = 6.0;              // needle peak over the profile's robust noise
  double min_confidence = 0.3;       // 1 - (second peak / needle peak)
};

// Why a gauge was not read (kNone when it was).
enum class Refusal {
  kNone,
  kNoDial,        // no dial found (only when no outline was given)
  kDialCut,       // the outline leaves the frame: both ends of the scale must be visible
  kDialTooSmall,  // fewer pixels than min_radius_px
  kTooOblique,    // seen at more than max_view_angle_deg
  kNoNeedle,      // no needle stands out from the face (contrast, noise, a rival peak)
  kOffScale,      // the needle points outside the known scale
};
const char* to_string(Refusal r);

struct GaugeReading {
  bool readable = false;
  Refusal refusal = Refusal::kNoDial;
  Ellipse dial;                 // the outline used (given or found), frame pixels
  double view_angle_deg = 0.0;  // acos(minor / major) of the outline
  double angle_deg = 0.0;  // needle, rectified image angle in [0, 360); valid when a peak was found
  std::optional<double> value;  // on the scale, when a scale was given and the gauge was read
  double confidence = 0.0;      // [0, 1]: 1 - second peak / needle peak, times min(1, snr / 12)
  double contrast = 0.0;        // needle peak against the face, grey levels
  double snr = 0.0;             // needle peak / robust noise of the angular profile
  // The share of the dial's rim that shows (FoundDial::rim_support), when the reader found the
  // dial; nullopt when the outline was given.
  std::optional<double> rim_support;
};

// Reads one frame (BGR or grey, 8-bit). `dial` is the outline in frame pixels, or nullopt to find
// it (locate_dial, which also gives the rim support). Thread-safe; allocates only per call.
GaugeReading read_gauge(const cv::Mat& frame, const std::optional<Ellipse>& dial,
                        const ReaderOptions& options = {},
                        const std::optional<GaugeScale>& scale = std::nullopt);

// Smallest absolute difference of two angles in degrees, in [0, 180].
double angle_difference_deg(double a, double b);

// Rectified image angle (degrees, [0, 360)) of the direction from `pivot` to `point`, both frame
// pixels, in the frame of `outline` (the convention read_gauge reports).
double rectified_angle_deg(const Ellipse& outline, const cv::Point2d& pivot,
                           const cv::Point2d& point);

}  // namespace wmfc::reading

// The layout of a procedural scene (scene.h): what stands on the wall and where, and how it is
// lit, drawn by random_procedural_scene and painted by paint_layout (procedural_paint.h). World
// units are mm on the wall plane, the target dial centred at the origin, y down.
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "simulator/gauge.h"
#include "simulator/random.h"

namespace wmfc::synth {

enum class Wall { kConcrete, kBlocks, kCladding, kBoards, kTiles };
enum class Finish { kPainted, kSteel, kCladding };
enum class Mount { kPipeBelow, kPipeBeside, kPanel, kBracket };

// A straight pipe (or a gauge's stem), horizontal or vertical; mm.
struct Pipe {
  cv::Point2d a, b;  // axis end points (horizontal or vertical)
  double radius = 50;
  cv::Scalar colour;
  Finish finish = Finish::kPainted;
  double flange_spacing = 0;  // mm between flanges along the axis; 0 = none
  double flange_phase = 0;
  bool vertical() const { return std::abs(a.x - b.x) < 1e-9; }
};

// A cabinet or junction box; `conduit`: a conduit runs down from its bottom.
struct Box {
  cv::Rect2d r;  // mm
  cv::Scalar colour;
  std::string label;
  bool warning = false;
  bool conduit = false;
};

struct Sign {
  cv::Rect2d r;  // mm
  cv::Scalar background, ink;
  std::string text;
};

// A valve's hand wheel on a pipe.
struct Wheel {
  cv::Point2d c;
  double radius = 80;  // mm
  cv::Scalar colour;
  double phase = 0;  // rad, the spokes' angle
};

// Another gauge on the wall (not the target), on its own stem.
struct SmallGauge {
  cv::Point2d c;
  GaugeStyle style;
  double value = 0.5;  // needle position, fraction of the scale
};

// A lamp's pool of light: brightness x (1 + gain exp(-d^2 / 2 sigma^2)).
struct Light {
  cv::Point2d c;
  double sigma = 800, gain = 0.3;  // mm, relative
};

// Colours are BGR 0..255; lengths mm.
struct ProceduralLayout {
  Wall wall = Wall::kConcrete;
  cv::Scalar wall_colour;
  double pattern_a = 400, pattern_b = 200;  // block / panel / board sizes (mm)
  std::vector<double> board_edges;          // x positions of board gaps
  bool has_floor = false;
  double floor_y = 1200;
  cv::Scalar floor_colour;
  bool safety_line = false;
  std::vector<Pipe> pipes;  // includes the gauge's stem and main pipe
  std::vector<Box> boxes;
  std::vector<Sign> signs;
  std::vector<Wheel> wheels;
  std::vector<SmallGauge> small_gauges;
  std::vector<std::pair<cv::Point2d, double>> streaks;  // top point, length
  bool tray = false;
  double tray_y = -900, tray_height = 90;
  std::vector<cv::Scalar> cables;
  Mount mount = Mount::kPipeBelow;
  cv::Rect2d panel;  // kPanel: the plate the gauge sits on
  cv::Scalar panel_colour;
  bool stem_valve = false;
  cv::Scalar valve_handle;
  // Lighting
  double brightness = 1.0;
  cv::Point2d gradient;  // relative change per metre
  std::vector<Light> lights;
  cv::Scalar tint{1, 1, 1};
  cv::Point2d shadow_offset{10, 20};  // per mm of stand-off
  double shadow_strength = 0.4, shadow_blur = 12;
  std::uint64_t noise_seed = 0;
};

// The rectangle a pipe covers (its axis, thickened by the radius).
cv::Rect2d pipe_box(const Pipe& p);

// Another moment's light on the same layout: the overall level, the gradient, the colour
// temperature and each lamp's gain redrawn from the ranges random_procedural_scene draws them
// from; the lamps' places and the drop shadows stay.
void redraw_light_levels(Rng& rng, ProceduralLayout* layout);

}  // namespace wmfc::synth

// Procedural analog gauges: a random style (face, bezel, ticks, numerals, bands, needle), the
// static part painted into the scene, and the needle as a polygon that the renderer projects
// and draws in every frame (so the reading can flicker).
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "simulator/painter.h"
#include "simulator/random.h"

namespace wmfc::synth {

struct Band {
  double from = 0, to = 0;  // fractions of the scale
  cv::Scalar colour;
};

struct GaugeStyle {
  double radius = 60.0;      // outer bezel radius (world units); the dial outline
  double bezel_width = 0.1;  // fraction of radius
  int bezel_kind = 0;        // 0 chrome, 1 black, 2 brass, 3 painted
  cv::Scalar bezel_colour;
  cv::Scalar face_colour;
  cv::Scalar ink_colour;  // ticks and numerals
  double sweep = 270.0;   // degrees of the scale
  int major_ticks = 10;   // intervals
  int minor_per_major = 5;
  double tick_radius = 0.88;  // fraction of the face radius
  double major_length = 0.15, minor_length = 0.07;
  double major_width = 0.025, minor_width = 0.01;
  bool tick_arc = false;
  bool numerals = true;
  double numeral_radius = 0.66;
  double numeral_height = 0.11;
  double full_scale = 10.0;
  std::string units = "bar";
  std::string brand;
  bool inner_scale = false;  // a second, inner scale in another colour (e.g. psi over kPa)
  cv::Scalar inner_colour;
  std::vector<Band> bands;
  bool max_pointer = false;
  double max_pointer_value = 0.8;
  // Needle
  int needle_kind = 0;          // 0 tapered, 1 lance with arrow head, 2 with counterweight tail
  double needle_length = 0.85;  // fraction of the face radius
  double needle_width = 0.05;
  cv::Scalar needle_colour;
  double hub_radius = 0.07;
  cv::Scalar hub_colour;
  int font = 0;  // cv::HersheyFonts

  double face_radius() const { return radius * (1.0 - bezel_width); }
  // Dial angle (rad, image convention: from +x toward +y) of a scale fraction in [0,1].
  double angle_of(double fraction) const;
};

GaugeStyle random_gauge_style(Rng& rng, double radius);

// Paints case, bezel, face, bands, ticks, numerals and text centred on `centre` (no needle).
void paint_gauge(Painter& painter, const GaugeStyle& style, const cv::Point2d& centre);

// The needle at scale fraction `value` as filled polygons in world coordinates, pivot at
// `centre`; its hub; and `n` points along the pointer from near the hub to the tip (what a
// reader looks at, used to measure how much of the needle is covered).
std::vector<std::vector<cv::Point2d>> needle_polygons(const GaugeStyle& style,
                                                      const cv::Point2d& centre, double value);
std::vector<cv::Point2d> needle_axis(const GaugeStyle& style, const cv::Point2d& centre,
                                     double value, int n);
std::vector<cv::Point2d> hub_polygon(const GaugeStyle& style, const cv::Point2d& centre);

}  // namespace wmfc::synth

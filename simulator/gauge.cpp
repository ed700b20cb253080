#include "simulator/gauge.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>

namespace wmfc::synth {

namespace {

const cv::Scalar kWhite(245, 245, 245), kCream(205, 232, 244), kLightGrey(222, 222, 218),
    kBlack(28, 28, 30), kYellow(60, 205, 240), kPaleBlue(238, 222, 200);
const cv::Scalar kInkDark(25, 25, 25), kInkLight(240, 240, 240);
const cv::Scalar kRed(40, 40, 200), kGreen(60, 165, 60), kAmber(40, 195, 235);

double clamp01(double v) {
  return v < 0 ? 0 : (v > 1 ? 1 : v);
}

std::string value_label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", std::round(v * 100.0) / 100.0);
  return buf;
}

std::vector<cv::Point2d> annulus_sector(const cv::Point2d& c, double r0, double r1, double a0,
                                        double a1) {
  std::vector<cv::Point2d> pts;
  const int n = std::max(4, static_cast<int>(std::abs(a1 - a0) / 0.05));
  for (int i = 0; i <= n; ++i) {
    const double a = a0 + (a1 - a0) * i / n;
    pts.push_back(c + r1 * cv::Point2d(std::cos(a), std::sin(a)));
  }
  for (int i = n; i >= 0; --i) {
    const double a = a0 + (a1 - a0) * i / n;
    pts.push_back(c + r0 * cv::Point2d(std::cos(a), std::sin(a)));
  }
  return pts;
}

}  // namespace

double GaugeStyle::angle_of(double fraction) const {
  const double start = M_PI / 2 + (2 * M_PI - sweep * M_PI / 180.0) / 2;
  return start + fraction * sweep * M_PI / 180.0;
}

GaugeStyle random_gauge_style(Rng& rng, double radius) {
  GaugeStyle s;
  s.radius = radius;
  s.bezel_kind = rng.integer(0, 3);
  s.bezel_width = rng.uniform(0.05, 0.16);
  switch (s.bezel_kind) {
    case 0:
      s.bezel_colour = cv::Scalar(200, 200, 198);
      break;
    case 1:
      s.bezel_colour = cv::Scalar(40, 40, 42);
      break;
    case 2:
      s.bezel_colour = cv::Scalar(60, 150, 195);
      break;
    default: {
      const std::vector<cv::Scalar> paints = {
          {40, 40, 170}, {150, 85, 35}, {120, 120, 118}, {60, 110, 50}, {30, 30, 30}};
      s.bezel_colour = rng.pick(paints);
    }
  }
  const double face = rng.uniform();
  if (face < 0.45) {
    s.face_colour = kWhite;
  } else if (face < 0.62) {
    s.face_colour = kCream;
  } else if (face < 0.74) {
    s.face_colour = kLightGrey;
  } else if (face < 0.88) {
    s.face_colour = kBlack;
  } else if (face < 0.94) {
    s.face_colour = kYellow;
  } else {
    s.face_colour = kPaleBlue;
  }
  s.face_colour = scale_colour(s.face_colour, rng.uniform(0.9, 1.03));
  const bool dark_face = s.face_colour[1] < 100;
  s.ink_colour = dark_face ? kInkLight : kInkDark;
  const std::vector<double> sweeps = {270, 270, 270, 240, 180, 300};
  s.sweep = rng.pick(sweeps);
  const std::vector<int> majors = {4, 5, 5, 6, 8, 10, 10};
  s.major_ticks = rng.pick(majors);
  const std::vector<int> minors = {2, 4, 5, 5, 10};
  s.minor_per_major = rng.pick(minors);
  s.tick_radius = rng.uniform(0.82, 0.93);
  s.major_length = rng.uniform(0.1, 0.2);
  s.minor_length = s.major_length * rng.uniform(0.35, 0.65);
  s.major_width = rng.uniform(0.015, 0.04);
  s.minor_width = s.major_width * rng.uniform(0.35, 0.7);
  s.tick_arc = rng.chance(0.45);
  s.numerals = rng.chance(0.92);
  s.numeral_radius = s.tick_radius - s.major_length - rng.uniform(0.09, 0.15);
  s.numeral_height = rng.uniform(0.08, 0.13);
  const std::vector<double> full = {1,  1.6, 2.5, 4,   6,   10,  16,  25,
                                    40, 60,  100, 160, 250, 400, 1000};
  s.full_scale = rng.pick(full);
  const std::vector<std::string> units = {"bar", "psi", "kPa", "MPa", "bar", "kg/cm2", "C"};
  s.units = rng.pick(units);
  const std::vector<std::string> brands = {"",     "",         "WIKA-LIKE", "PROCESS", "NUOVA",
                                           "ACME", "EN 837-1", "CL 1.6",    "HYDRA"};
  s.brand = rng.pick(brands);
  s.inner_scale = rng.chance(0.25);
  s.inner_colour = dark_face ? cv::Scalar(80, 200, 255) : kRed;
  if (rng.chance(0.45)) {
    // Coloured bands: a green normal range, then amber and/or red toward full scale.
    const double g0 = rng.uniform(0.0, 0.3), g1 = rng.uniform(0.55, 0.75);
    const double a1 = std::min(0.95, g1 + rng.uniform(0.08, 0.15));
    if (rng.chance(0.7)) s.bands.push_back({g0, g1, kGreen});
    if (rng.chance(0.6)) s.bands.push_back({g1, a1, kAmber});
    s.bands.push_back({a1, 1.0, kRed});
  }
  s.max_pointer = rng.chance(0.1);
  s.max_pointer_value = rng.uniform(0.5, 0.95);
  s.needle_kind = rng.integer(0, 2);
  s.needle_length = rng.uniform(0.72, 0.92);
  s.needle_width = rng.uniform(0.03, 0.075);
  const double needle = rng.uniform();
  if (dark_face) {
    s.needle_colour = needle < 0.6 ? cv::Scalar(235, 235, 235) : cv::Scalar(30, 120, 245);
  } else {
    s.needle_colour = needle < 0.6   ? cv::Scalar(20, 20, 22)
                      : needle < 0.9 ? kRed
                                     : cv::Scalar(30, 120, 245);
  }
  s.hub_radius = rng.uniform(0.045, 0.1);
  s.hub_colour = rng.chance(0.5) ? s.needle_colour : cv::Scalar(150, 150, 150);
  const std::vector<int> fonts = {cv::FONT_HERSHEY_SIMPLEX, cv::FONT_HERSHEY_DUPLEX,
                                  cv::FONT_HERSHEY_PLAIN, cv::FONT_HERSHEY_SIMPLEX};
  s.font = rng.pick(fonts);
  return s;
}

void paint_gauge(Painter& p, const GaugeStyle& s, const cv::Point2d& c) {
  const double r = s.radius, rf = s.face_radius();
  const double aa = 1.0 / p.px_per_unit();  // one pixel in world units, for edge coverage
  // Case side: the gauge body stands off the wall, its rim shows below and to the right.
  p.disc(c + cv::Point2d(0.04 * r, 0.05 * r), r * 1.005, scale_colour(s.bezel_colour, 0.45));

  // Bezel: a lit ring. Light from the upper left; chrome and brass also get a sharp highlight.
  const double light = -3 * M_PI / 4;
  const bool shiny = s.bezel_kind == 0 || s.bezel_kind == 2;
  p.shade(cv::Rect2d(c.x - r - 1, c.y - r - 1, 2 * r + 2, 2 * r + 2),
          [&](const cv::Point2d& w, cv::Scalar* out) {
            const cv::Point2d d = w - c;
            const double rr = std::hypot(d.x, d.y);
            if (rr > r + aa || rr < rf - aa) return false;
            const double t = clamp01((rr - rf) / (r - rf));
            const double facing = std::cos(std::atan2(d.y, d.x) - light);
            double v = 0.72 + 0.28 * facing * (1.0 - 2.0 * t);
            if (shiny)
              v += 0.35 * std::exp(-std::pow((t - 0.35) / 0.12, 2)) * std::max(0.0, facing);
            *out = scale_colour(s.bezel_colour, v);
            (*out)[3] = clamp01((r - rr) / aa + 0.5);
            return true;
          });
  // Face, slightly darker toward the rim (the bezel shades it).
  p.shade(cv::Rect2d(c.x - rf - 1, c.y - rf - 1, 2 * rf + 2, 2 * rf + 2),
          [&](const cv::Point2d& w, cv::Scalar* out) {
            const cv::Point2d d = w - c;
            const double rr = std::hypot(d.x, d.y);
            if (rr > rf + aa) return false;
            const double q = rr / rf;
            *out = scale_colour(s.face_colour, 1.0 - 0.14 * q * q * q * q);
            (*out)[3] = clamp01((rf - rr) / aa + 0.5);
            return true;
          });

  const double rt = s.tick_radius * rf;
  for (const Band& b : s.bands) {
    p.polygon(annulus_sector(c, rt - 0.07 * rf, rt, s.angle_of(b.from), s.angle_of(b.to)),
              b.colour);
  }
  if (s.tick_arc) {
    std::vector<cv::Point2d> arc;
    for (int i = 0; i <= 90; ++i) {
      const double a = s.angle_of(i / 90.0);
      arc.push_back(c + rt * cv::Point2d(std::cos(a), std::sin(a)));
    }
    p.polyline(arc, false, s.ink_colour, s.minor_width * rf);
  }
  const int minor_total = s.major_ticks * s.minor_per_major;
  for (int i = 0; i <= minor_total; ++i) {
    const bool major = i % s.minor_per_major == 0;
    const double a = s.angle_of(static_cast<double>(i) / minor_total);
    const cv::Point2d dir(std::cos(a), std::sin(a));
    const double len = (major ? s.major_length : s.minor_length) * rf;
    p.line(c + (rt - len) * dir, c + rt * dir, s.ink_colour,
           (major ? s.major_width : s.minor_width) * rf);
  }
  if (s.numerals) {
    for (int k = 0; k <= s.major_ticks; ++k) {
      const double a = s.angle_of(static_cast<double>(k) / s.major_ticks);
      const cv::Point2d at = c + s.numeral_radius * rf * cv::Point2d(std::cos(a), std::sin(a));
      p.text(value_label(s.full_scale * k / s.major_ticks), at, s.numeral_height * rf, s.ink_colour,
             0.12, s.font);
    }
  }
  if (s.inner_scale) {
    const double ri = (s.numeral_radius - 0.17) * rf;
    for (int k = 0; k <= s.major_ticks; k += 2) {
      const double a = s.angle_of(static_cast<double>(k) / s.major_ticks);
      const cv::Point2d dir(std::cos(a), std::sin(a));
      p.line(c + (ri + 0.02 * rf) * dir, c + (ri + 0.07 * rf) * dir, s.inner_colour, 0.012 * rf);
      p.text(value_label(s.full_scale * 14.5 * k / s.major_ticks), c + (ri - 0.07 * rf) * dir,
             0.06 * rf, s.inner_colour, 0.12, s.font);
    }
  }
  p.text(s.units, c + cv::Point2d(0, 0.3 * rf), 0.09 * rf, s.ink_colour, 0.12, s.font);
  if (!s.brand.empty()) {
    p.text(s.brand, c + cv::Point2d(0, 0.5 * rf), 0.055 * rf, s.ink_colour, 0.1, s.font);
  }
  if (s.max_pointer) {
    GaugeStyle drag = s;
    drag.needle_kind = 0;
    drag.needle_width = 0.025;
    drag.needle_length = s.tick_radius - 0.02;
    for (const auto& poly : needle_polygons(drag, c, s.max_pointer_value))
      p.polygon(poly, kRed);
  }
}

std::vector<std::vector<cv::Point2d>> needle_polygons(const GaugeStyle& s, const cv::Point2d& c,
                                                      double value) {
  const double rf = s.face_radius();
  const double len = s.needle_length * rf, w = s.needle_width * rf;
  std::vector<std::vector<cv::Point2d>> local;
  switch (s.needle_kind) {
    case 0:  // tapered
      local.push_back(
          {{-0.22 * len, -0.5 * w}, {len, -0.08 * w}, {len, 0.08 * w}, {-0.22 * len, 0.5 * w}});
      break;
    case 1:  // lance with arrow head
      local.push_back({{-0.15 * len, -0.3 * w},
                       {0.78 * len, -0.25 * w},
                       {0.78 * len, -0.6 * w},
                       {len, 0.0},
                       {0.78 * len, 0.6 * w},
                       {0.78 * len, 0.25 * w},
                       {-0.15 * len, 0.3 * w}});
      break;
    default: {  // thin pointer with a round counterweight on its tail
      local.push_back(
          {{-0.3 * len, -0.3 * w}, {len, -0.06 * w}, {len, 0.06 * w}, {-0.3 * len, 0.3 * w}});
      std::vector<cv::Point2d> tail;
      for (int i = 0; i < 16; ++i) {
        const double a = 2 * M_PI * i / 16.0;
        tail.emplace_back(-0.28 * len + 0.9 * w * std::cos(a), 0.9 * w * std::sin(a));
      }
      local.push_back(tail);
    }
  }
  const double a = s.angle_of(value);
  const double ca = std::cos(a), sa = std::sin(a);
  std::vector<std::vector<cv::Point2d>> out;
  for (const auto& poly : local) {
    std::vector<cv::Point2d> q;
    q.reserve(poly.size());
    for (const auto& v : poly)
      q.push_back(c + cv::Point2d(ca * v.x - sa * v.y, sa * v.x + ca * v.y));
    out.push_back(std::move(q));
  }
  return out;
}

std::vector<cv::Point2d> needle_axis(const GaugeStyle& s, const cv::Point2d& c, double value,
                                     int n) {
  const double len = s.needle_length * s.face_radius();
  const double a = s.angle_of(value);
  const cv::Point2d dir(std::cos(a), std::sin(a));
  std::vector<cv::Point2d> out;
  for (int i = 0; i < n; ++i)
    out.push_back(c + (0.15 + 0.85 * i / (n - 1.0)) * len * dir);
  return out;
}

std::vector<cv::Point2d> hub_polygon(const GaugeStyle& s, const cv::Point2d& c) {
  std::vector<cv::Point2d> out;
  const double r = s.hub_radius * s.face_radius();
  for (int i = 0; i < 20; ++i) {
    const double a = 2 * M_PI * i / 20;
    out.push_back(c + r * cv::Point2d(std::cos(a), std::sin(a)));
  }
  return out;
}

}  // namespace wmfc::synth

#include "simulator/fixture_paint.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "simulator/gauge.h"

namespace wmfc::synth {

namespace {

// Cross-section brightness of a lit cylinder, s in [-1, 1] across the axis (-1 = lit side).
double cylinder(double s, Finish finish) {
  const double body = std::sqrt(std::max(0.0, 1.0 - s * s));
  double v = 0.45 + 0.5 * body * (1.0 - 0.35 * s);
  if (finish != Finish::kPainted)
    v += 0.35 * std::exp(-std::pow((s + 0.4) / 0.14, 2));
  else
    v += 0.12 * std::exp(-std::pow((s + 0.4) / 0.2, 2));
  return v;
}

}  // namespace

void paint_pipe(Painter& p, const Pipe& pipe) {
  const cv::Rect2d box = pipe_box(pipe);
  if (!p.touches(box)) return;
  const bool vertical = pipe.vertical();
  const double axis = vertical ? pipe.a.x : pipe.a.y;
  const cv::Scalar colour =
      pipe.finish == Finish::kCladding ? cv::Scalar(190, 192, 195) : pipe.colour;
  const double aa = 1.0 / p.px_per_unit();
  const cv::Rect2d clipped = box & p.world_bounds();
  // The shading depends only on the distance across the axis: one colour per line.
  p.shade_lines(clipped, !vertical, [&](double w, cv::Scalar* out) {
    const double d = w - axis;
    if (std::abs(d) > pipe.radius + aa) return false;
    *out = scale_colour(colour, cylinder(d / pipe.radius, pipe.finish));
    (*out)[3] = std::min(1.0, (pipe.radius - std::abs(d)) / aa + 0.5);
    return true;
  });
  const double lo = vertical ? std::min(pipe.a.y, pipe.b.y) : std::min(pipe.a.x, pipe.b.x);
  const double hi = vertical ? std::max(pipe.a.y, pipe.b.y) : std::max(pipe.a.x, pipe.b.x);
  const cv::Rect2d vis = p.world_bounds();
  const double vis_lo = vertical ? vis.y : vis.x,
               vis_hi = vertical ? vis.y + vis.height : vis.x + vis.width;
  auto across = [&](double along, double half_len, double r, const cv::Scalar& c) {
    const cv::Rect2d r2 = vertical ? cv::Rect2d(axis - r, along - half_len, 2 * r, 2 * half_len)
                                   : cv::Rect2d(along - half_len, axis - r, 2 * half_len, 2 * r);
    if (!p.touches(r2)) return;
    p.shade_lines(r2 & vis, !vertical, [&](double w, cv::Scalar* out) {
      *out = scale_colour(c, cylinder((w - axis) / r, Finish::kSteel) * 0.9);
      return true;
    });
  };
  // Only the bands inside the visible part are drawn (pipes are long).
  auto first = [&](double spacing, double phase) {
    const double start = lo + std::fmod(phase, spacing);
    return start + std::max(0.0, std::floor((vis_lo - 400 - start) / spacing)) * spacing;
  };
  if (pipe.finish == Finish::kCladding) {
    for (double s = first(900, pipe.flange_phase); s < std::min(hi, vis_hi + 400); s += 900) {
      across(s, 4, pipe.radius * 1.02, cv::Scalar(150, 150, 150));
    }
  } else if (pipe.flange_spacing > 0) {
    for (double s = first(pipe.flange_spacing, pipe.flange_phase); s < std::min(hi, vis_hi + 400);
         s += pipe.flange_spacing) {
      const double fr = pipe.radius * 1.45 + 8, hl = std::max(6.0, 0.18 * pipe.radius);
      across(s, hl, fr, scale_colour(pipe.colour, 0.9));
      for (int k = -1; k <= 1; k += 2) {
        for (int j = 0; j < 3; ++j) {
          const double off = (j - 1) * 0.8 * fr;
          const cv::Point2d bolt =
              vertical ? cv::Point2d(axis + off, s + k * hl) : cv::Point2d(s + k * hl, axis + off);
          p.disc(bolt, std::max(2.0, 0.06 * fr), cv::Scalar(70, 70, 70));
        }
      }
    }
  }
}

void paint_wheel(Painter& p, const Wheel& w) {
  if (!p.touches(cv::Rect2d(w.c.x - w.radius, w.c.y - w.radius, 2 * w.radius, 2 * w.radius)))
    return;
  const double t = 0.12 * w.radius;
  p.disc(w.c, 0.35 * w.radius, cv::Scalar(80, 80, 80));
  std::vector<cv::Point2d> rim;
  for (int i = 0; i <= 48; ++i) {
    const double a = 2 * M_PI * i / 48;
    rim.push_back(w.c + (w.radius - t / 2) * cv::Point2d(std::cos(a), std::sin(a)));
  }
  for (int k = 0; k < 4; ++k) {
    const double a = w.phase + k * M_PI / 2;
    p.line(w.c, w.c + (w.radius - t) * cv::Point2d(std::cos(a), std::sin(a)),
           scale_colour(w.colour, 0.8), 0.6 * t);
  }
  p.polyline(rim, false, w.colour, t);
  p.polyline(rim, false, scale_colour(w.colour, 1.25), 0.3 * t);
  p.disc(w.c, 0.15 * w.radius, scale_colour(w.colour, 0.7));
}

void paint_box(Painter& p, const Box& b) {
  if (!p.touches(cv::Rect2d(b.r.x - 50, b.r.y - 50, b.r.width + 100, b.r.height + 1000))) return;
  if (b.conduit) {
    const double cx = b.r.x + 0.5 * b.r.width;
    paint_pipe(p, {{cx, b.r.y + b.r.height},
                   {cx, b.r.y + b.r.height + 6000},
                   12,
                   cv::Scalar(120, 120, 120),
                   Finish::kSteel});
  }
  p.rect(b.r, b.colour);
  const double e = std::min(b.r.width, b.r.height) * 0.03 + 4;
  p.rect(cv::Rect2d(b.r.x, b.r.y, b.r.width, e), scale_colour(b.colour, 1.2));
  p.rect(cv::Rect2d(b.r.x, b.r.y, e, b.r.height), scale_colour(b.colour, 1.1));
  p.rect(cv::Rect2d(b.r.x, b.r.y + b.r.height - e, b.r.width, e), scale_colour(b.colour, 0.65));
  p.rect(cv::Rect2d(b.r.x + b.r.width - e, b.r.y, e, b.r.height), scale_colour(b.colour, 0.75));
  p.line({b.r.x + 0.5 * b.r.width, b.r.y + 2 * e},
         {b.r.x + 0.5 * b.r.width, b.r.y + b.r.height - 2 * e}, scale_colour(b.colour, 0.6), 2.5);
  p.rect(cv::Rect2d(b.r.x + 0.5 * b.r.width + 15, b.r.y + 0.45 * b.r.height, 14, 60),
         cv::Scalar(40, 40, 40));
  const cv::Rect2d plate(b.r.x + 0.12 * b.r.width, b.r.y + 0.1 * b.r.height, 0.3 * b.r.width,
                         0.08 * b.r.height);
  p.rect(plate, cv::Scalar(235, 235, 235));
  p.text(b.label, {plate.x + 0.5 * plate.width, plate.y + 0.5 * plate.height}, 0.55 * plate.height,
         cv::Scalar(30, 30, 30), 0.12);
  if (b.warning) {
    const double s = 0.22 * std::min(b.r.width, b.r.height);
    const cv::Point2d c(b.r.x + 0.7 * b.r.width, b.r.y + 0.25 * b.r.height);
    p.polygon({c + cv::Point2d(0, -s * 0.6), c + cv::Point2d(0.55 * s, 0.4 * s),
               c + cv::Point2d(-0.55 * s, 0.4 * s)},
              cv::Scalar(20, 20, 20));
    p.polygon({c + cv::Point2d(0, -s * 0.45), c + cv::Point2d(0.43 * s, 0.32 * s),
               c + cv::Point2d(-0.43 * s, 0.32 * s)},
              cv::Scalar(20, 200, 245));
    p.text("!", c + cv::Point2d(0, 0.05 * s), 0.35 * s, cv::Scalar(20, 20, 20), 0.2);
  }
}

void paint_sign(Painter& p, const Sign& s) {
  if (!p.touches(s.r)) return;
  p.rect(s.r, s.background);
  const double e = 0.06 * s.r.height;
  p.polyline({s.r.tl(), {s.r.x + s.r.width, s.r.y}, s.r.br(), {s.r.x, s.r.y + s.r.height}}, true,
             s.ink, e);
  const double h =
      std::min(0.45 * s.r.height, 1.6 * s.r.width / std::max<std::size_t>(1, s.text.size()) / 1.1);
  p.text(s.text, {s.r.x + 0.5 * s.r.width, s.r.y + 0.5 * s.r.height}, h, s.ink, 0.14);
}

void paint_tray(Painter& p, const ProceduralLayout& L) {
  const cv::Rect2d r(-9000, L.tray_y, 18000, L.tray_height);
  if (!p.touches(r)) return;
  const double rail = 0.12 * L.tray_height;
  for (std::size_t i = 0; i < L.cables.size(); ++i) {
    const double y = L.tray_y + rail + (i + 0.5) * (L.tray_height - 2 * rail) / L.cables.size();
    const double cr = 0.5 * (L.tray_height - 2 * rail) / L.cables.size();
    paint_pipe(p, {{-9000, y}, {9000, y}, cr, L.cables[i], Finish::kPainted});
  }
  const cv::Scalar metal(160, 162, 165);
  p.rect(cv::Rect2d(r.x, r.y, r.width, rail), metal);
  p.rect(cv::Rect2d(r.x, r.y + r.height - rail, r.width, rail), scale_colour(metal, 0.75));
  const cv::Rect2d vis = p.world_bounds();
  for (double x = std::floor(vis.x / 300) * 300; x < vis.x + vis.width; x += 300) {
    p.rect(cv::Rect2d(x, r.y, 0.3 * rail, r.height), scale_colour(metal, 0.85));
  }
}

void paint_small_gauge(Painter& p, const SmallGauge& g) {
  if (!p.touches(cv::Rect2d(g.c.x - 1.2 * g.style.radius, g.c.y - 1.2 * g.style.radius,
                            2.4 * g.style.radius, 2.4 * g.style.radius))) {
    return;
  }
  paint_gauge(p, g.style, g.c);
  for (const auto& poly : needle_polygons(g.style, g.c, g.value))
    p.polygon(poly, g.style.needle_colour);
  p.polygon(hub_polygon(g.style, g.c), g.style.hub_colour);
}

}  // namespace wmfc::synth

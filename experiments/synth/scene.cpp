#include "experiments/synth/scene.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace wmfc::synth {

namespace {

enum class Wall { kConcrete, kBlocks, kCladding, kBoards, kTiles };
enum class Finish { kPainted, kSteel, kCladding };
enum class Mount { kPipeBelow, kPipeBeside, kPanel, kBracket };

struct Pipe {
  cv::Point2d a, b;  // axis end points (horizontal or vertical)
  double radius = 50;
  cv::Scalar colour;
  Finish finish = Finish::kPainted;
  double flange_spacing = 0;  // 0 = none
  double flange_phase = 0;
  bool vertical() const { return std::abs(a.x - b.x) < 1e-9; }
};

struct Box {
  cv::Rect2d r;
  cv::Scalar colour;
  std::string label;
  bool warning = false;
  bool conduit = false;
};

struct Sign {
  cv::Rect2d r;
  cv::Scalar background, ink;
  std::string text;
};

struct Wheel {
  cv::Point2d c;
  double radius = 80;
  cv::Scalar colour;
  double phase = 0;
};

struct SmallGauge {
  cv::Point2d c;
  GaugeStyle style;
  double value = 0.5;
};

struct Light {
  cv::Point2d c;
  double sigma = 800, gain = 0.3;
};

}  // namespace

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

namespace {

cv::Scalar jitter_colour(Rng& rng, const cv::Scalar& c, double amount) {
  const double f = rng.uniform(1 - amount, 1 + amount);
  return scale_colour(cv::Scalar(c[0] * rng.uniform(0.95, 1.05), c[1] * rng.uniform(0.95, 1.05),
                                 c[2] * rng.uniform(0.95, 1.05)),
                      f);
}

const std::vector<cv::Scalar>& pipe_paints() {
  static const std::vector<cv::Scalar> p = {{50, 150, 200}, {60, 110, 50},   {40, 40, 160},
                                            {150, 110, 50}, {180, 180, 175}, {90, 90, 90},
                                            {30, 180, 220}, {120, 120, 60},  {200, 200, 200}};
  return p;
}

// Does a rectangle keep clear of the gauge's neighbourhood?
bool clear_of_gauge(const cv::Rect2d& r, double radius, double margin) {
  const cv::Rect2d keep(-radius * margin, -radius * margin, 2 * radius * margin,
                        2 * radius * margin);
  return (r & keep).area() <= 0;
}

cv::Rect2d pipe_box(const Pipe& p) {
  const double x0 = std::min(p.a.x, p.b.x) - p.radius, y0 = std::min(p.a.y, p.b.y) - p.radius;
  return {x0, y0, std::abs(p.a.x - p.b.x) + 2 * p.radius, std::abs(p.a.y - p.b.y) + 2 * p.radius};
}

}  // namespace

ProceduralScene random_procedural_scene(Rng& rng, double radius) {
  ProceduralScene out;
  Rng style_rng = rng.fork(1);
  out.gauge = random_gauge_style(style_rng, radius);
  auto layout = std::make_shared<ProceduralLayout>();
  ProceduralLayout& L = *layout;
  L.noise_seed = rng.next();

  const int wall = rng.integer(0, 4);
  L.wall = static_cast<Wall>(wall);
  switch (L.wall) {
    case Wall::kConcrete: {
      const std::vector<cv::Scalar> c = {
          {150, 150, 148}, {168, 170, 172}, {118, 124, 128}, {135, 145, 150}};
      L.wall_colour = rng.pick(c);
      out.wall_name = "concrete";
      break;
    }
    case Wall::kBlocks: {
      const std::vector<cv::Scalar> c = {{190, 215, 225}, {170, 200, 170}, {210, 190, 160},
                                         {165, 165, 162}, {75, 100, 65},   {200, 200, 200}};
      L.wall_colour = rng.pick(c);
      L.pattern_a = 400, L.pattern_b = 200;
      out.wall_name = "block wall";
      break;
    }
    case Wall::kCladding: {
      const std::vector<cv::Scalar> c = {
          {172, 172, 168}, {150, 130, 110}, {215, 215, 210}, {110, 130, 100}};
      L.wall_colour = rng.pick(c);
      L.pattern_a = rng.uniform(60, 120);
      out.wall_name = "metal cladding";
      break;
    }
    case Wall::kBoards: {
      const std::vector<cv::Scalar> c = {{38, 38, 40}, {55, 50, 46}, {70, 72, 75}, {60, 80, 95}};
      L.wall_colour = rng.pick(c);
      double x = -8000;
      while (x < 8000) {
        L.board_edges.push_back(x);
        x += rng.uniform(90, 260);
      }
      out.wall_name = "boards";
      break;
    }
    case Wall::kTiles: {
      const std::vector<cv::Scalar> c = {{225, 225, 220}, {200, 212, 200}, {215, 200, 185}};
      L.wall_colour = rng.pick(c);
      L.pattern_a = rng.chance(0.5) ? 150 : 200;
      out.wall_name = "tiles";
      break;
    }
  }
  L.wall_colour = jitter_colour(rng, L.wall_colour, 0.08);
  L.has_floor = rng.chance(0.6);
  L.floor_y = radius + rng.uniform(500, 1500);
  const std::vector<cv::Scalar> floors = {
      {110, 110, 105}, {70, 120, 80}, {60, 100, 150}, {90, 90, 95}};
  L.floor_colour = jitter_colour(rng, rng.pick(floors), 0.1);
  L.safety_line = rng.chance(0.5);

  // How the gauge is mounted.
  L.mount = static_cast<Mount>(rng.integer(0, 3));
  const double stem_r = radius * rng.uniform(0.1, 0.15);
  const cv::Scalar brass(60, 140, 185), steel(175, 175, 172);
  const cv::Scalar stem_colour = rng.chance(0.5) ? brass : steel;
  Pipe main;
  main.radius = rng.uniform(25, 110);
  main.colour = jitter_colour(rng, rng.pick(pipe_paints()), 0.1);
  main.finish =
      rng.chance(0.3) ? Finish::kSteel : (rng.chance(0.15) ? Finish::kCladding : Finish::kPainted);
  main.flange_spacing = rng.chance(0.6) ? rng.uniform(900, 2500) : 0;
  main.flange_phase = rng.uniform(0, 2500);
  const double span = 9000;
  switch (L.mount) {
    case Mount::kPipeBelow: {
      const double y = radius + rng.uniform(0.5, 2.2) * radius + main.radius;
      main.a = {-span, y}, main.b = {span, y};
      L.pipes.push_back(main);
      L.pipes.push_back({{0, 0}, {0, y}, stem_r, stem_colour, Finish::kSteel});
      break;
    }
    case Mount::kPipeBeside: {
      const double side = rng.sign();
      const double x = side * (radius + rng.uniform(0.6, 2.0) * radius + main.radius);
      const double y = radius + rng.uniform(0.4, 1.2) * radius;
      main.a = {x, -span}, main.b = {x, span};
      L.pipes.push_back(main);
      L.pipes.push_back({{0, 0}, {0, y}, stem_r, stem_colour, Finish::kSteel});
      L.pipes.push_back({{0, y}, {x, y}, stem_r, stem_colour, Finish::kSteel});
      break;
    }
    case Mount::kPanel: {
      const double w = radius * rng.uniform(3.0, 7.0), h = radius * rng.uniform(3.0, 6.0);
      L.panel = cv::Rect2d(-w * rng.uniform(0.3, 0.7), -h * rng.uniform(0.3, 0.6), w, h);
      const std::vector<cv::Scalar> c = {
          {170, 170, 165}, {140, 120, 100}, {200, 205, 210}, {60, 60, 62}};
      L.panel_colour = jitter_colour(rng, rng.pick(c), 0.08);
      break;
    }
    case Mount::kBracket: {
      L.pipes.push_back(
          {{0, 0}, {0, radius + rng.uniform(2, 8) * radius}, stem_r, stem_colour, Finish::kSteel});
      break;
    }
  }
  L.stem_valve = L.mount != Mount::kPanel && rng.chance(0.35);
  L.valve_handle = rng.chance(0.6) ? cv::Scalar(20, 190, 240) : cv::Scalar(30, 30, 190);

  // Other pipes, clear of the gauge.
  const int n_pipes = rng.integer(1, 5);
  for (int i = 0; i < n_pipes; ++i) {
    Pipe p;
    p.radius = rng.uniform(15, 160);
    p.colour = jitter_colour(rng, rng.pick(pipe_paints()), 0.1);
    p.finish = rng.chance(0.25) ? Finish::kSteel
                                : (rng.chance(0.2) ? Finish::kCladding : Finish::kPainted);
    p.flange_spacing = rng.chance(0.5) ? rng.uniform(800, 2500) : 0;
    p.flange_phase = rng.uniform(0, 2500);
    for (int attempt = 0; attempt < 10; ++attempt) {
      if (rng.chance(0.55)) {
        const double y = rng.sign() * rng.uniform(2.0 * radius, 2200);
        p.a = {-span, y}, p.b = {span, y};
      } else {
        const double x = rng.sign() * rng.uniform(2.5 * radius, 3000);
        p.a = {x, -span}, p.b = {x, span};
      }
      if (clear_of_gauge(pipe_box(p), radius, 1.5)) {
        L.pipes.push_back(p);
        if (rng.chance(0.35)) {
          Wheel w;
          const double along = rng.uniform(-1500, 1500);
          w.c = p.vertical() ? cv::Point2d(p.a.x, along) : cv::Point2d(along, p.a.y);
          w.radius = rng.uniform(1.2, 2.5) * p.radius;
          const std::vector<cv::Scalar> wc = {
              {30, 30, 180}, {20, 180, 230}, {30, 30, 30}, {60, 120, 40}};
          w.colour = rng.pick(wc);
          w.phase = rng.uniform(0, M_PI);
          if (clear_of_gauge(
                  cv::Rect2d(w.c.x - w.radius, w.c.y - w.radius, 2 * w.radius, 2 * w.radius),
                  radius, 1.4)) {
            L.wheels.push_back(w);
          }
        }
        break;
      }
    }
  }
  // Cabinets and junction boxes.
  const int n_boxes = rng.integer(0, 4);
  const std::vector<cv::Scalar> box_colours = {{190, 195, 200}, {160, 160, 158}, {140, 110, 60},
                                               {60, 60, 60},    {120, 150, 170}, {200, 200, 180}};
  const std::vector<std::string> labels = {"JB-101", "MCC 4", "P-204",  "LCP-2", "PUMP 3",
                                           "400V",   "FIRE",  "E-STOP", "TB-07", "V-12"};
  for (int i = 0; i < n_boxes; ++i) {
    Box b;
    const double w = rng.uniform(200, 900), h = rng.uniform(200, 1000);
    b.r = cv::Rect2d(rng.uniform(-3000, 3000), rng.uniform(-2000, 1500), w, h);
    if (!clear_of_gauge(b.r, radius, 1.6)) continue;
    b.colour = jitter_colour(rng, rng.pick(box_colours), 0.06);
    b.label = rng.pick(labels);
    b.warning = rng.chance(0.4);
    b.conduit = rng.chance(0.5);
    L.boxes.push_back(b);
  }
  const int n_signs = rng.integer(0, 3);
  const std::vector<std::string> texts = {"DANGER", "CAUTION", "HIGH PRESSURE", "P-101", "NO ENTRY",
                                          "STEAM",  "AIR",     "WATER",         "EXIT",  "PPE"};
  for (int i = 0; i < n_signs; ++i) {
    Sign s;
    const double w = rng.uniform(150, 600);
    s.r = cv::Rect2d(rng.uniform(-3000, 3000), rng.uniform(-2000, 1200), w,
                     w * rng.uniform(0.3, 0.6));
    if (!clear_of_gauge(s.r, radius, 1.6)) continue;
    const int kind = rng.integer(0, 3);
    const cv::Scalar bg[] = {{20, 200, 240}, {150, 80, 20}, {30, 30, 190}, {240, 240, 240}};
    const cv::Scalar ink[] = {{20, 20, 20}, {240, 240, 240}, {240, 240, 240}, {30, 30, 30}};
    s.background = bg[kind];
    s.ink = ink[kind];
    s.text = rng.pick(texts);
    L.signs.push_back(s);
  }
  const int n_small = rng.integer(0, 2);
  for (int i = 0; i < n_small; ++i) {
    SmallGauge g;
    Rng srng = rng.fork(100 + static_cast<std::uint64_t>(i));
    g.style = random_gauge_style(srng, radius * rng.uniform(0.45, 1.0));
    g.c = {rng.sign() * rng.uniform(3.5, 12) * radius, rng.uniform(-6, 6) * radius};
    g.value = rng.uniform(0.05, 0.95);
    if (!clear_of_gauge(cv::Rect2d(g.c.x - 1.5 * g.style.radius, g.c.y - 1.5 * g.style.radius,
                                   3 * g.style.radius, 3 * g.style.radius),
                        radius, 1.6)) {
      continue;
    }
    L.small_gauges.push_back(g);
    L.pipes.push_back({g.c, g.c + cv::Point2d(0, rng.uniform(2, 10) * g.style.radius),
                       g.style.radius * 0.13, rng.chance(0.5) ? brass : steel, Finish::kSteel});
  }
  const int n_streaks = rng.integer(0, 8);
  for (int i = 0; i < n_streaks; ++i) {
    L.streaks.push_back(
        {{rng.uniform(-3000, 3000), rng.uniform(-2500, 500)}, rng.uniform(200, 1500)});
  }
  L.tray = rng.chance(0.4);
  L.tray_y = -radius - rng.uniform(400, 1400);
  L.tray_height = rng.uniform(60, 150);
  const std::vector<cv::Scalar> cable = {
      {30, 30, 30}, {40, 40, 40}, {30, 60, 160}, {140, 90, 30}, {60, 60, 60}};
  for (int i = rng.integer(2, 6); i > 0; --i)
    L.cables.push_back(rng.pick(cable));

  // Lighting: overall level, a gradient, lamp pools and a colour temperature.
  L.brightness = rng.uniform(0.7, 1.15);
  L.gradient = {rng.normal(0, 0.12), rng.normal(0, 0.12)};
  for (int i = rng.integer(0, 3); i > 0; --i) {
    L.lights.push_back({{rng.uniform(-3000, 3000), rng.uniform(-2500, 500)},
                        rng.uniform(500, 1800),
                        rng.uniform(0.15, 0.5)});
  }
  const double warm = rng.uniform(-1, 1);
  L.tint = {1.0 - 0.06 * warm, 1.0, 1.0 + 0.06 * warm};
  L.shadow_offset = {rng.uniform(-0.5, 0.5), rng.uniform(0.1, 0.6)};
  L.shadow_strength = rng.uniform(0.2, 0.5);
  L.shadow_blur = rng.uniform(4, 25);
  out.layout = layout;
  return out;
}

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

void paint_wall(Painter& p, const ProceduralLayout& L, bool fine, std::uint64_t grain_seed) {
  cv::Mat& img = p.image();
  const cv::Mat n1 = world_noise(p, 450, L.noise_seed);
  const cv::Mat n2 = world_noise(p, 95, L.noise_seed + 1);
  const cv::Mat n3 = world_noise(p, 22, L.noise_seed + 2);
  cv::Mat shade = 1.0 + 0.10 * n1 + 0.05 * n2 + (L.wall == Wall::kConcrete ? 0.05 : 0.02) * n3;
  if (fine) {
    cv::Mat grain(img.size(), CV_32F);
    cv::RNG rng(grain_seed);
    rng.fill(grain, cv::RNG::NORMAL, 0.0, 0.025);
    shade += grain;
  }
  std::vector<cv::Mat> ch(3);
  for (int k = 0; k < 3; ++k) {
    shade.convertTo(ch[static_cast<std::size_t>(k)], CV_8U, L.wall_colour[k]);
  }
  cv::merge(ch, img);
  const cv::Rect2d vis = p.world_bounds();
  const cv::Scalar dark = scale_colour(L.wall_colour, 0.72),
                   light = scale_colour(L.wall_colour, 1.12);
  switch (L.wall) {
    case Wall::kBlocks: {
      for (double y = std::floor(vis.y / L.pattern_b) * L.pattern_b; y < vis.y + vis.height;
           y += L.pattern_b) {
        p.line({vis.x, y}, {vis.x + vis.width, y}, dark, 9);
        const int row = static_cast<int>(std::floor(y / L.pattern_b));
        const double shift = (row % 2 == 0) ? 0.0 : 0.5 * L.pattern_a;
        for (double x = std::floor(vis.x / L.pattern_a) * L.pattern_a + shift - L.pattern_a;
             x < vis.x + vis.width; x += L.pattern_a) {
          p.line({x, y}, {x, y + L.pattern_b}, dark, 9);
        }
      }
      break;
    }
    case Wall::kCladding: {
      for (double x = std::floor(vis.x / L.pattern_a) * L.pattern_a; x < vis.x + vis.width;
           x += L.pattern_a) {
        p.line({x, vis.y}, {x, vis.y + vis.height}, dark, 0.18 * L.pattern_a);
        p.line({x + 0.25 * L.pattern_a, vis.y}, {x + 0.25 * L.pattern_a, vis.y + vis.height}, light,
               0.12 * L.pattern_a);
      }
      break;
    }
    case Wall::kBoards: {
      for (double x : L.board_edges) {
        if (x < vis.x - 10 || x > vis.x + vis.width + 10) continue;
        p.line({x, vis.y}, {x, vis.y + vis.height}, scale_colour(L.wall_colour, 0.55), 6);
        p.line({x + 5, vis.y}, {x + 5, vis.y + vis.height}, scale_colour(L.wall_colour, 1.35), 3);
      }
      break;
    }
    case Wall::kTiles: {
      for (double y = std::floor(vis.y / L.pattern_a) * L.pattern_a; y < vis.y + vis.height;
           y += L.pattern_a) {
        p.line({vis.x, y}, {vis.x + vis.width, y}, dark, 3);
      }
      for (double x = std::floor(vis.x / L.pattern_a) * L.pattern_a; x < vis.x + vis.width;
           x += L.pattern_a) {
        p.line({x, vis.y}, {x, vis.y + vis.height}, dark, 3);
      }
      break;
    }
    case Wall::kConcrete: {
      for (double y = std::floor(vis.y / 600) * 600; y < vis.y + vis.height; y += 600) {
        for (double x = std::floor(vis.x / 900) * 900; x < vis.x + vis.width; x += 900) {
          p.disc({x + 150, y + 150}, 12, scale_colour(L.wall_colour, 0.6));
        }
      }
      break;
    }
  }
  // Grime streaks running down from a point: darkening that fades downward and sideways
  // (a separable profile, applied as a multiplicative factor).
  for (const auto& [top, len] : L.streaks) {
    const double w = 30 + 0.05 * len;
    const cv::Point2d a = p.to_px({top.x - w, top.y}), b = p.to_px({top.x + w, top.y + len});
    const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(a.x), static_cast<int>(a.y)),
                                  cv::Point(static_cast<int>(b.x) + 1, static_cast<int>(b.y) + 1)) &
                         cv::Rect(0, 0, img.cols, img.rows);
    if (roi.width < 2 || roi.height < 2) continue;
    cv::Mat down(roi.height, 1, CV_32F), across(1, roi.width, CV_32F);
    for (int y = 0; y < roi.height; ++y) {
      const double u = (p.to_world({0, roi.y + y + 0.5}).y - top.y) / len;
      down.at<float>(y) = static_cast<float>(0.4 * 0.35 * std::max(0.0, 1 - u));
    }
    for (int x = 0; x < roi.width; ++x) {
      const double d = (p.to_world({roi.x + x + 0.5, 0}).x - top.x) / w;
      across.at<float>(x) = static_cast<float>(std::exp(-4 * d * d));
    }
    cv::Mat dark = down * across;  // outer product
    cv::Mat factor;
    dark.convertTo(factor, CV_8U, -128.0, 128.0);
    cv::Mat factor3;
    cv::merge(std::vector<cv::Mat>{factor, factor, factor}, factor3);
    cv::Mat target = img(roi);
    cv::multiply(target, factor3, target, 1.0 / 128.0);
  }
  if (L.has_floor && vis.y + vis.height > L.floor_y) {
    const cv::Rect2d floor(vis.x, L.floor_y, vis.width, vis.y + vis.height - L.floor_y + 10);
    p.shade_lines(floor & vis, true, [&](double y, cv::Scalar* out) {
      const double depth = (y - L.floor_y) / 1500.0;
      *out = scale_colour(L.floor_colour, 0.8 + 0.25 * std::min(1.0, depth));
      return true;
    });
    p.rect(cv::Rect2d(vis.x, L.floor_y - 80, vis.width, 80), scale_colour(L.wall_colour, 0.6));
    if (L.safety_line)
      p.rect(cv::Rect2d(vis.x, L.floor_y + 300, vis.width, 80), cv::Scalar(20, 190, 235));
  }
}

// Soft drop shadows of everything that stands off the wall.
void paint_shadows(Painter& p, const ProceduralLayout& L, const GaugeStyle& gauge) {
  const double k = 4.0;
  cv::Mat mask(std::max(1, p.image().rows / 4), std::max(1, p.image().cols / 4), CV_8U,
               cv::Scalar(0));
  Painter m(mask, p.origin(), p.px_per_unit() / k);
  auto off = [&](double standoff) { return L.shadow_offset * standoff; };
  for (const auto& pipe : L.pipes) {
    const cv::Point2d o = off(pipe.radius * 1.2 + 20);
    const double r = pipe.radius;
    const cv::Point2d n = pipe.vertical() ? cv::Point2d(r, 0) : cv::Point2d(0, r);
    m.polygon({pipe.a + o + n, pipe.b + o + n, pipe.b + o - n, pipe.a + o - n}, cv::Scalar(255));
  }
  for (const auto& b : L.boxes) {
    const cv::Point2d o = off(std::min(250.0, 0.3 * std::min(b.r.width, b.r.height)));
    m.rect(cv::Rect2d(b.r.x + o.x, b.r.y + o.y, b.r.width, b.r.height), cv::Scalar(255));
  }
  for (const auto& w : L.wheels)
    m.disc(w.c + off(w.radius), w.radius * 0.9, cv::Scalar(180));
  for (const auto& g : L.small_gauges)
    m.disc(g.c + off(g.style.radius * 0.8), g.style.radius, cv::Scalar(255));
  if (L.mount == Mount::kPanel) {
    m.rect(cv::Rect2d(L.panel.x + off(40).x, L.panel.y + off(40).y, L.panel.width, L.panel.height),
           cv::Scalar(255));
  }
  m.disc(off(gauge.radius * 0.9), gauge.radius * 1.02, cv::Scalar(255));
  const double sigma = std::max(0.6, L.shadow_blur * m.px_per_unit());
  cv::GaussianBlur(mask, mask, cv::Size(0, 0), sigma);
  // Transmission as an 8-bit factor (128 = 1.0), applied at full resolution.
  cv::Mat factor;
  mask.convertTo(factor, CV_8U, -128.0 * L.shadow_strength / 255.0, 128.0);
  cv::Mat big;
  cv::resize(factor, big, p.image().size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat big3;
  cv::merge(std::vector<cv::Mat>{big, big, big}, big3);
  cv::multiply(p.image(), big3, p.image(), 1.0 / 128.0);
}

void paint_lighting(Painter& p, const ProceduralLayout& L) {
  cv::Mat& img = p.image();
  const int gw = std::max(2, img.cols / 8), gh = std::max(2, img.rows / 8);
  // Light level per channel (tint included) as an 8-bit factor, 128 = 1.0.
  cv::Mat field(gh, gw, CV_8UC3);
  for (int y = 0; y < gh; ++y) {
    for (int x = 0; x < gw; ++x) {
      const cv::Point2d w = p.to_world({(x + 0.5) * img.cols / gw, (y + 0.5) * img.rows / gh});
      double v = L.brightness * (1.0 + L.gradient.x * w.x / 1000.0 + L.gradient.y * w.y / 1000.0);
      for (const auto& light : L.lights) {
        const double d2 =
            (w.x - light.c.x) * (w.x - light.c.x) + (w.y - light.c.y) * (w.y - light.c.y);
        v *= 1.0 + light.gain * std::exp(-0.5 * d2 / (light.sigma * light.sigma));
      }
      v = std::max(0.3, std::min(1.6, v));
      for (int c = 0; c < 3; ++c) {
        field.at<cv::Vec3b>(y, x)[c] = cv::saturate_cast<uchar>(128.0 * v * L.tint[c]);
      }
    }
  }
  cv::Mat big;
  cv::resize(field, big, img.size(), 0, 0, cv::INTER_LINEAR);
  cv::multiply(img, big, img, 1.0 / 128.0);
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

void paint_all(Painter& p, const ProceduralScene& scene, bool fine, std::uint64_t seed) {
  const ProceduralLayout& L = *scene.layout;
  const GaugeStyle& g = scene.gauge;
  paint_wall(p, L, fine, seed);
  paint_shadows(p, L, g);
  paint_tray(p, L);
  if (L.mount == Mount::kPanel) {
    p.rect(L.panel, L.panel_colour);
    const double e = 6;
    p.rect(cv::Rect2d(L.panel.x, L.panel.y, L.panel.width, e), scale_colour(L.panel_colour, 1.2));
    p.rect(cv::Rect2d(L.panel.x, L.panel.y + L.panel.height - e, L.panel.width, e),
           scale_colour(L.panel_colour, 0.6));
    for (int i = 0; i < 4; ++i) {
      const cv::Point2d c(L.panel.x + (i % 2 ? L.panel.width - 20 : 20),
                          L.panel.y + (i / 2 ? L.panel.height - 20 : 20));
      p.disc(c, 5, scale_colour(L.panel_colour, 0.5));
    }
  }
  for (const auto& b : L.boxes)
    paint_box(p, b);
  for (const auto& s : L.signs)
    paint_sign(p, s);
  for (const auto& pipe : L.pipes)
    paint_pipe(p, pipe);
  for (const auto& w : L.wheels)
    paint_wheel(p, w);
  for (const auto& sg : L.small_gauges)
    paint_small_gauge(p, sg);
  if (L.mount != Mount::kPanel && !L.pipes.empty()) {
    // Hex socket under the gauge and, sometimes, a ball valve with its lever on the stem.
    const Pipe& stem =
        L.mount == Mount::kPipeBelow || L.mount == Mount::kPipeBeside ? L.pipes[1] : L.pipes[0];
    const double r = stem.radius;
    p.rect(cv::Rect2d(-1.9 * r, g.radius * 0.92, 3.8 * r, 2.2 * r), scale_colour(stem.colour, 0.8));
    p.rect(cv::Rect2d(-1.2 * r, g.radius * 0.92, 0.8 * r, 2.2 * r),
           scale_colour(stem.colour, 1.15));
    if (L.stem_valve) {
      const double y = g.radius + 4.5 * r;
      p.rect(cv::Rect2d(-2.2 * r, y, 4.4 * r, 3.0 * r), cv::Scalar(170, 170, 170));
      p.line({0, y + 1.5 * r}, {-9 * r, y + 0.8 * r}, L.valve_handle, 1.3 * r);
    }
  }
  paint_gauge(p, g, {0, 0});
  paint_lighting(p, L);
}

cv::Mat feather_alpha(cv::Size size, int border) {
  cv::Mat a(size, CV_8U);
  for (int y = 0; y < size.height; ++y) {
    uchar* row = a.ptr<uchar>(y);
    const int dy = std::min(y, size.height - 1 - y);
    for (int x = 0; x < size.width; ++x) {
      const int d = std::min(dy, std::min(x, size.width - 1 - x));
      row[x] = static_cast<uchar>(std::min(255, 255 * d / std::max(1, border)));
    }
  }
  return a;
}

}  // namespace

cv::Matx33d SceneLayer::world_to_level(int level) const {
  const double s = px_per_unit / static_cast<double>(1 << level);
  return cv::Matx33d(s, 0, -origin.x * s - 0.5, 0, s, -origin.y * s - 0.5, 0, 0, 1);
}

cv::Rect2d SceneLayer::world_rect() const {
  return {origin.x, origin.y, levels[0].cols / px_per_unit, levels[0].rows / px_per_unit};
}

void build_levels(SceneLayer* layer, int min_size) {
  layer->levels.resize(1);
  while (layer->levels.size() < 7) {
    const cv::Mat& last = layer->levels.back();
    if (last.cols / 2 < min_size || last.rows / 2 < min_size) break;
    cv::Mat half;
    // Even sizes keep the 2x2 boxes aligned with the level above.
    cv::Mat src = last(cv::Rect(0, 0, last.cols & ~1, last.rows & ~1));
    cv::resize(src, half, cv::Size(src.cols / 2, src.rows / 2), 0, 0, cv::INTER_AREA);
    layer->levels.push_back(half);
  }
}

Scene paint_procedural_scene(const ProceduralScene& ps, const cv::Rect2d& view_bounds,
                             double fine_ppu, int factor, std::uint64_t seed) {
  const double r = ps.gauge.radius;
  const double coarse_ppu = fine_ppu / factor;
  // Fine layer: the neighbourhood seen once zoomed in. Its origin sits on the coarse grid so
  // a box-filtered copy lands exactly on coarse pixels.
  const double step = 1.0 / coarse_ppu;
  cv::Rect2d want(-5.5 * r, -3.4 * r, 11.0 * r, 6.8 * r);
  const cv::Rect2d all = want | view_bounds;
  const cv::Point2d coarse_origin(std::floor(all.x / step) * step, std::floor(all.y / step) * step);
  const int coarse_w =
      static_cast<int>(std::ceil((all.x + all.width - coarse_origin.x) / step)) + 1;
  const int coarse_h =
      static_cast<int>(std::ceil((all.y + all.height - coarse_origin.y) / step)) + 1;
  const int cells_x = static_cast<int>(std::ceil(want.width / step));
  const int cells_y = static_cast<int>(std::ceil(want.height / step));
  const cv::Point2d fine_origin(
      coarse_origin.x + std::floor((want.x - coarse_origin.x) / step) * step,
      coarse_origin.y + std::floor((want.y - coarse_origin.y) / step) * step);
  Scene scene;
  scene.source = "procedural:" + ps.wall_name;
  scene.dial.rx = scene.dial.ry = r;
  scene.gauge = ps.gauge;

  SceneLayer coarse;
  coarse.origin = coarse_origin;
  coarse.px_per_unit = coarse_ppu;
  coarse.levels.push_back(cv::Mat(coarse_h, coarse_w, CV_8UC3));
  {
    Painter p(coarse.levels[0], coarse.origin, coarse.px_per_unit);
    paint_all(p, ps, false, mix_seed(seed, 1));
  }
  SceneLayer fine;
  fine.origin = fine_origin;
  fine.px_per_unit = fine_ppu;
  cv::Mat fine_bgr(cells_y * factor, cells_x * factor, CV_8UC3);
  {
    Painter p(fine_bgr, fine.origin, fine.px_per_unit);
    paint_all(p, ps, true, mix_seed(seed, 2));
  }
  // Paste the box-filtered fine layer into the coarse one, feathered at its border.
  const int fx = static_cast<int>(std::lround((fine_origin.x - coarse_origin.x) / step));
  const int fy = static_cast<int>(std::lround((fine_origin.y - coarse_origin.y) / step));
  cv::Mat small;
  cv::resize(fine_bgr, small, cv::Size(cells_x, cells_y), 0, 0, cv::INTER_AREA);
  const cv::Rect dst = cv::Rect(fx, fy, cells_x, cells_y) & cv::Rect(0, 0, coarse_w, coarse_h);
  if (dst.area() > 0) {
    const cv::Mat a = feather_alpha(small.size(), 6);
    for (int y = dst.y; y < dst.y + dst.height; ++y) {
      cv::Vec3b* c = coarse.levels[0].ptr<cv::Vec3b>(y);
      const cv::Vec3b* s = small.ptr<cv::Vec3b>(y - fy);
      const uchar* al = a.ptr<uchar>(y - fy);
      for (int x = dst.x; x < dst.x + dst.width; ++x) {
        const int t = al[x - fx];
        for (int k = 0; k < 3; ++k)
          c[x][k] = static_cast<uchar>((c[x][k] * (255 - t) + s[x - fx][k] * t + 127) / 255);
      }
    }
  }
  build_levels(&coarse);
  cv::Mat fine_bgra;
  cv::Mat alpha = feather_alpha(fine_bgr.size(), 12 * factor / 4);
  cv::merge(std::vector<cv::Mat>{fine_bgr, alpha}, fine_bgra);
  std::vector<cv::Mat> split;
  cv::split(fine_bgr, split);
  split.push_back(alpha);
  cv::merge(split, fine_bgra);
  fine.levels.push_back(fine_bgra);
  build_levels(&fine);
  scene.layers.push_back(std::move(coarse));
  scene.layers.push_back(std::move(fine));
  return scene;
}

Scene photo_scene(const PhotoDial& photo, const cv::Mat& image) {
  Scene scene;
  scene.photo = true;
  scene.source = photo.file;
  scene.dial = photo.dial;
  scene.dial.center = {0, 0};
  scene.base_view_angle_deg = photo.view_angle_deg;
  SceneLayer layer;
  layer.origin = -photo.dial.center - cv::Point2d(0.5, 0.5);  // CSV centres are pixel indices
  layer.px_per_unit = 1.0;
  layer.levels.push_back(image);
  build_levels(&layer);
  scene.layers.push_back(std::move(layer));
  return scene;
}

}  // namespace wmfc::synth

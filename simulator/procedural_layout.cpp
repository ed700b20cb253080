#include "simulator/procedural_layout.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "simulator/painter.h"
#include "simulator/random.h"
#include "simulator/scene.h"

namespace wmfc::synth {

cv::Rect2d pipe_box(const Pipe& p) {
  const double x0 = std::min(p.a.x, p.b.x) - p.radius, y0 = std::min(p.a.y, p.b.y) - p.radius;
  return {x0, y0, std::abs(p.a.x - p.b.x) + 2 * p.radius, std::abs(p.a.y - p.b.y) + 2 * p.radius};
}

namespace {

constexpr double kPipeSpan = 9000;  // half the length of the long pipes: past any view
const cv::Scalar kBrass(60, 140, 185), kBrightSteel(175, 175, 172);  // stems and fittings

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

// The wall's kind, colour and pattern, and the floor in front of it; returns the wall's name.
std::string draw_wall(Rng& rng, double radius, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
  std::string name;
  const int wall = rng.integer(0, 4);
  L.wall = static_cast<Wall>(wall);
  switch (L.wall) {
    case Wall::kConcrete: {
      const std::vector<cv::Scalar> c = {
          {150, 150, 148}, {168, 170, 172}, {118, 124, 128}, {135, 145, 150}};
      L.wall_colour = rng.pick(c);
      name = "concrete";
      break;
    }
    case Wall::kBlocks: {
      const std::vector<cv::Scalar> c = {{190, 215, 225}, {170, 200, 170}, {210, 190, 160},
                                         {165, 165, 162}, {75, 100, 65},   {200, 200, 200}};
      L.wall_colour = rng.pick(c);
      L.pattern_a = 400, L.pattern_b = 200;
      name = "block wall";
      break;
    }
    case Wall::kCladding: {
      const std::vector<cv::Scalar> c = {
          {172, 172, 168}, {150, 130, 110}, {215, 215, 210}, {110, 130, 100}};
      L.wall_colour = rng.pick(c);
      L.pattern_a = rng.uniform(60, 120);
      name = "metal cladding";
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
      name = "boards";
      break;
    }
    case Wall::kTiles: {
      const std::vector<cv::Scalar> c = {{225, 225, 220}, {200, 212, 200}, {215, 200, 185}};
      L.wall_colour = rng.pick(c);
      L.pattern_a = rng.chance(0.5) ? 150 : 200;
      name = "tiles";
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
  return name;
}

// How the gauge is mounted: on a stem from a pipe below or beside it, on a panel, or on a
// bracket; sometimes with a ball valve on the stem.
void draw_mount(Rng& rng, double radius, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
  L.mount = static_cast<Mount>(rng.integer(0, 3));
  const double stem_r = radius * rng.uniform(0.1, 0.15);
  const cv::Scalar stem_colour = rng.chance(0.5) ? kBrass : kBrightSteel;
  Pipe main;
  main.radius = rng.uniform(25, 110);
  main.colour = jitter_colour(rng, rng.pick(pipe_paints()), 0.1);
  main.finish =
      rng.chance(0.3) ? Finish::kSteel : (rng.chance(0.15) ? Finish::kCladding : Finish::kPainted);
  main.flange_spacing = rng.chance(0.6) ? rng.uniform(900, 2500) : 0;
  main.flange_phase = rng.uniform(0, 2500);
  switch (L.mount) {
    case Mount::kPipeBelow: {
      const double y = radius + rng.uniform(0.5, 2.2) * radius + main.radius;
      main.a = {-kPipeSpan, y}, main.b = {kPipeSpan, y};
      L.pipes.push_back(main);
      L.pipes.push_back({{0, 0}, {0, y}, stem_r, stem_colour, Finish::kSteel});
      break;
    }
    case Mount::kPipeBeside: {
      const double side = rng.sign();
      const double x = side * (radius + rng.uniform(0.6, 2.0) * radius + main.radius);
      const double y = radius + rng.uniform(0.4, 1.2) * radius;
      main.a = {x, -kPipeSpan}, main.b = {x, kPipeSpan};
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
}

// Other pipes, clear of the gauge, some with a hand wheel.
void draw_pipes(Rng& rng, double radius, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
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
        p.a = {-kPipeSpan, y}, p.b = {kPipeSpan, y};
      } else {
        const double x = rng.sign() * rng.uniform(2.5 * radius, 3000);
        p.a = {x, -kPipeSpan}, p.b = {x, kPipeSpan};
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
}

// Cabinets and junction boxes, then signs, each dropped when it would come near the gauge.
void draw_boxes_and_signs(Rng& rng, double radius, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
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
}

// Smaller gauges of their own style, each on a stem.
void draw_small_gauges(Rng& rng, double radius, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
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
                       g.style.radius * 0.13, rng.chance(0.5) ? kBrass : kBrightSteel,
                       Finish::kSteel});
  }
}

// Grime streaks, and a cable tray above the gauge.
void draw_streaks_and_tray(Rng& rng, double radius, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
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
}

// Lighting: overall level, a gradient, lamp pools, a colour temperature, and the drop shadows'
// direction, strength and softness.
void draw_lighting(Rng& rng, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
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
}

}  // namespace

void redraw_light_levels(Rng& rng, ProceduralLayout* layout) {
  ProceduralLayout& L = *layout;
  L.brightness = rng.uniform(0.7, 1.15);
  L.gradient = {rng.normal(0, 0.12), rng.normal(0, 0.12)};
  for (auto& light : L.lights)
    light.gain = rng.uniform(0.15, 0.5);
  const double warm = rng.uniform(-1, 1);
  L.tint = {1.0 - 0.06 * warm, 1.0, 1.0 + 0.06 * warm};
}

// The parts are drawn in a fixed order from one stream (the gauge's style from its own): the
// order is part of what a seed means.
ProceduralScene random_procedural_scene(Rng& rng, double radius) {
  ProceduralScene out;
  Rng style_rng = rng.fork(1);
  out.gauge = random_gauge_style(style_rng, radius);
  auto layout = std::make_shared<ProceduralLayout>();
  layout->noise_seed = rng.next();
  out.wall_name = draw_wall(rng, radius, layout.get());
  draw_mount(rng, radius, layout.get());
  draw_pipes(rng, radius, layout.get());
  draw_boxes_and_signs(rng, radius, layout.get());
  draw_small_gauges(rng, radius, layout.get());
  draw_streaks_and_tray(rng, radius, layout.get());
  draw_lighting(rng, layout.get());
  out.layout = layout;
  return out;
}

}  // namespace wmfc::synth

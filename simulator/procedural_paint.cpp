#include "simulator/procedural_paint.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "simulator/fixture_paint.h"
#include "simulator/gauge.h"
#include "simulator/procedural_layout.h"

namespace wmfc::synth {

namespace {

// The wall's colour under world-anchored noise (and, on the fine layer, a per-pixel grain).
void paint_wall_surface(Painter& p, const ProceduralLayout& L, bool fine,
                        std::uint64_t grain_seed) {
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
}

// Joints, seams and gaps of the wall kind, drawn only where the layer sees them.
void paint_wall_pattern(Painter& p, const ProceduralLayout& L) {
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
}

// Grime streaks running down from a point: darkening that fades downward and sideways
// (a separable profile, applied as a multiplicative factor).
void paint_streaks(Painter& p, const ProceduralLayout& L) {
  cv::Mat& img = p.image();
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
}

// The floor, darker toward the wall, with a skirting and sometimes a painted safety line.
void paint_floor(Painter& p, const ProceduralLayout& L) {
  const cv::Rect2d vis = p.world_bounds();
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

void paint_wall(Painter& p, const ProceduralLayout& L, bool fine, std::uint64_t grain_seed) {
  paint_wall_surface(p, L, fine, grain_seed);
  paint_wall_pattern(p, L);
  paint_streaks(p, L);
  paint_floor(p, L);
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

// The plate a panel-mounted gauge sits on, with bevelled edges and four screws.
void paint_panel(Painter& p, const ProceduralLayout& L) {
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

// Hex socket under the gauge and, sometimes, a ball valve with its lever on the stem.
void paint_stem_fittings(Painter& p, const ProceduralLayout& L, const GaugeStyle& g) {
  const Pipe& stem =
      L.mount == Mount::kPipeBelow || L.mount == Mount::kPipeBeside ? L.pipes[1] : L.pipes[0];
  const double r = stem.radius;
  p.rect(cv::Rect2d(-1.9 * r, g.radius * 0.92, 3.8 * r, 2.2 * r), scale_colour(stem.colour, 0.8));
  p.rect(cv::Rect2d(-1.2 * r, g.radius * 0.92, 0.8 * r, 2.2 * r), scale_colour(stem.colour, 1.15));
  if (L.stem_valve) {
    const double y = g.radius + 4.5 * r;
    p.rect(cv::Rect2d(-2.2 * r, y, 4.4 * r, 3.0 * r), cv::Scalar(170, 170, 170));
    p.line({0, y + 1.5 * r}, {-9 * r, y + 0.8 * r}, L.valve_handle, 1.3 * r);
  }
}

}  // namespace

// Back to front: what stands off the wall covers the wall and its shadows; the light falls on
// everything alike.
void paint_layout(Painter& p, const ProceduralScene& scene, bool fine, std::uint64_t seed) {
  const ProceduralLayout& L = *scene.layout;
  const GaugeStyle& g = scene.gauge;
  paint_wall(p, L, fine, seed);
  paint_shadows(p, L, g);
  paint_tray(p, L);
  if (L.mount == Mount::kPanel) paint_panel(p, L);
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
  if (L.mount != Mount::kPanel && !L.pipes.empty()) paint_stem_fittings(p, L, g);
  paint_gauge(p, g, {0, 0});
  paint_lighting(p, L);
}

}  // namespace wmfc::synth

#include "simulator/scene.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "simulator/painter.h"
#include "simulator/procedural_paint.h"

namespace wmfc::synth {

namespace {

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

int level_for(const SceneLayer& layer, const cv::Matx33d& frame_to_world, cv::Size frame) {
  const cv::Matx33d m = layer.world_to_level(0) * frame_to_world;
  auto map = [&](double x, double y) {
    const cv::Vec3d q = m * cv::Vec3d(x, y, 1);
    return cv::Point2d(q[0] / q[2], q[1] / q[2]);
  };
  const double cx = 0.5 * frame.width, cy = 0.5 * frame.height;
  const cv::Point2d a = map(cx, cy), b = map(cx + 1, cy), c = map(cx, cy + 1);
  const double area = std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
  const double scale = std::sqrt(area);
  int level = scale > 1 ? static_cast<int>(std::floor(std::log2(scale))) : 0;
  return std::max(0, std::min(static_cast<int>(layer.levels.size()) - 1, level));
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

cv::Mat compose_frame(const Scene& scene, const cv::Matx33d& h, cv::Size frame) {
  const cv::Matx33d hinv = h.inv();
  const SceneLayer& base = scene.layers[0];
  const int l0 = level_for(base, hinv, frame);
  cv::Mat out;
  bool base_needed = true;
  const SceneLayer* fine = scene.layers.size() > 1 ? &scene.layers[1] : nullptr;
  int lf = 0;
  bool use_fine = false;
  if (fine) {
    lf = level_for(*fine, hinv, frame);
    const int k = static_cast<int>(std::lround(std::log2(fine->px_per_unit / base.px_per_unit)));
    use_fine = lf < l0 + k;
    if (use_fine) {
      // Skip the base when the fine layer (inside its feathered border) fills the frame.
      const cv::Rect2d r = fine->world_rect();
      const double feather = 16.0 / fine->px_per_unit * (1 << lf);
      const cv::Rect2d core(r.x + feather, r.y + feather, r.width - 2 * feather,
                            r.height - 2 * feather);
      base_needed = false;
      for (const auto& p :
           project(hinv, std::vector<cv::Point2d>{{0, 0},
                                                  {1.0 * frame.width, 0},
                                                  {1.0 * frame.width, 1.0 * frame.height},
                                                  {0, 1.0 * frame.height}})) {
        if (!core.contains(p)) base_needed = true;
      }
    }
  }
  if (base_needed) {
    cv::warpPerspective(base.levels[static_cast<std::size_t>(l0)], out,
                        h * base.world_to_level(l0).inv(), frame, cv::INTER_LINEAR,
                        cv::BORDER_REPLICATE);
  }
  if (!use_fine) return out;
  const cv::Rect2d r = fine->world_rect();
  const auto quad = project(
      h, std::vector<cv::Point2d>{r.tl(), {r.x + r.width, r.y}, r.br(), {r.x, r.y + r.height}});
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const auto& q : quad)
    x0 = std::min(x0, q.x), y0 = std::min(y0, q.y), x1 = std::max(x1, q.x), y1 = std::max(y1, q.y);
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(-1e6, x0))),
                                          static_cast<int>(std::floor(std::max(-1e6, y0)))),
                                cv::Point(static_cast<int>(std::ceil(std::min(1e6, x1))) + 1,
                                          static_cast<int>(std::ceil(std::min(1e6, y1))) + 1)) &
                       cv::Rect(0, 0, frame.width, frame.height);
  if (roi.area() <= 0) return out;
  const cv::Matx33d shift(1, 0, -roi.x, 0, 1, -roi.y, 0, 0, 1);
  cv::Mat patch;
  cv::warpPerspective(fine->levels[static_cast<std::size_t>(lf)], patch,
                      shift * h * fine->world_to_level(lf).inv(), roi.size(), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0, 0));
  if (!base_needed && roi.size() == frame) {
    cv::cvtColor(patch, out, cv::COLOR_BGRA2BGR);
    return out;
  }
  if (!base_needed) {
    out.create(frame, CV_8UC3);
    out.setTo(cv::Scalar(0, 0, 0));
  }
  for (int y = 0; y < roi.height; ++y) {
    const cv::Vec4b* p = patch.ptr<cv::Vec4b>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y + roi.y) + roi.x;
    for (int x = 0; x < roi.width; ++x) {
      const int a = p[x][3];
      if (a == 0) continue;
      if (a == 255 || !base_needed) {
        o[x] = cv::Vec3b(p[x][0], p[x][1], p[x][2]);
        continue;
      }
      for (int c = 0; c < 3; ++c)
        o[x][c] = static_cast<uchar>((o[x][c] * (255 - a) + p[x][c] * a + 127) / 255);
    }
  }
  return out;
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
    paint_layout(p, ps, false, mix_seed(seed, 1));
  }
  SceneLayer fine;
  fine.origin = fine_origin;
  fine.px_per_unit = fine_ppu;
  cv::Mat fine_bgr(cells_y * factor, cells_x * factor, CV_8UC3);
  {
    Painter p(fine_bgr, fine.origin, fine.px_per_unit);
    paint_layout(p, ps, true, mix_seed(seed, 2));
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
  const cv::Mat alpha = feather_alpha(fine_bgr.size(), 12 * factor / 4);
  cv::merge(std::vector<cv::Mat>{fine_bgr, alpha}, fine_bgra);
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

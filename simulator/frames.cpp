#include "simulator/frames.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "simulator/camera.h"
#include "simulator/gauge.h"
#include "simulator/perturbations.h"
#include "simulator/random.h"

namespace wmfc::synth {

namespace {

void fill_projected(cv::Mat& img, const cv::Matx33d& h, const std::vector<cv::Point2d>& poly,
                    const cv::Scalar& colour) {
  std::vector<cv::Point> px;
  for (const auto& q : project(h, poly)) {
    px.emplace_back(static_cast<int>(std::lround(std::max(-1e5, std::min(1e5, q.x)) * 16)),
                    static_cast<int>(std::lround(std::max(-1e5, std::min(1e5, q.y)) * 16)));
  }
  const cv::Point* pts = px.data();
  const int n = static_cast<int>(px.size());
  cv::fillPoly(img, &pts, &n, 1, colour, cv::LINE_AA, 4);
}

std::vector<cv::Point2d> shrink(const std::vector<cv::Point2d>& poly, double amount) {
  cv::Point2d c(0, 0);
  for (const auto& p : poly)
    c += p;
  c *= 1.0 / poly.size();
  std::vector<cv::Point2d> out;
  for (const auto& p : poly) {
    const cv::Point2d d = p - c;
    const double len = std::hypot(d.x, d.y);
    out.push_back(len > amount ? p - d * (amount / len) : c);
  }
  return out;
}

void draw_dynamic(cv::Mat& img, const cv::Matx33d& h, const Plan& plan, double t) {
  if (!plan.photo && plan.procedural.layout) {
    const GaugeStyle& g = plan.procedural.gauge;
    const double v = reading_at(plan, t);
    // A faint needle shadow on the face, then the needle and its hub.
    const cv::Point2d off(0.012 * g.radius, 0.02 * g.radius);
    const auto c = project(h, plan.dial.center);
    const double rad =
        std::abs(project(h, plan.dial.center + cv::Point2d(g.radius, 0)).x - c.x) + 4;
    const cv::Rect roi = cv::Rect(static_cast<int>(c.x - rad), static_cast<int>(c.y - rad),
                                  static_cast<int>(2 * rad), static_cast<int>(2 * rad)) &
                         cv::Rect(0, 0, img.cols, img.rows);
    if (roi.area() > 0) {
      cv::Mat shade = img(roi).clone();
      const cv::Matx33d to_roi = cv::Matx33d(1, 0, -roi.x, 0, 1, -roi.y, 0, 0, 1) * h;
      for (auto poly : needle_polygons(g, plan.dial.center, v)) {
        for (auto& p : poly)
          p += off;
        fill_projected(shade, to_roi, poly, cv::Scalar(0, 0, 0));
      }
      cv::Mat dst = img(roi);
      cv::addWeighted(dst, 0.75, shade, 0.25, 0, dst);
    }
    for (const auto& poly : needle_polygons(g, plan.dial.center, v))
      fill_projected(img, h, poly, g.needle_colour);
    fill_projected(img, h, hub_polygon(g, plan.dial.center), g.hub_colour);
  }
  const double r = plan.dial.major();
  for (const auto& oc : plan.occluders) {
    const auto poly = oc.at(t);
    if (oc.string) {
      const cv::Point2d top = poly.front();
      fill_projected(img, h,
                     {top + cv::Point2d(-0.012 * r, -4 * r), top + cv::Point2d(0.012 * r, -4 * r),
                      top + cv::Point2d(0.012 * r, 0), top + cv::Point2d(-0.012 * r, 0)},
                     cv::Scalar(40, 40, 40));
    }
    fill_projected(img, h, poly, oc.edge_colour);
    fill_projected(img, h, shrink(poly, 0.03 * r), oc.colour);
  }
}

// Per-pixel map of a function of the world point seen by each pixel, evaluated on a grid
// `step` times coarser than the frame and interpolated.
template <class Fn>
cv::Mat world_map(const cv::Matx33d& hinv, cv::Size frame, int step, const Fn& fn) {
  const int gw = frame.width / step + 2, gh = frame.height / step + 2;
  cv::Mat grid(gh, gw, CV_32F);
  for (int y = 0; y < gh; ++y) {
    float* row = grid.ptr<float>(y);
    for (int x = 0; x < gw; ++x) {
      const cv::Vec3d q = hinv * cv::Vec3d(x * step, y * step, 1);
      row[x] = static_cast<float>(fn(cv::Point2d(q[0] / q[2], q[1] / q[2])));
    }
  }
  cv::Mat out;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1.0 / step, 0, 0, 0, 1.0 / step, 0);
  cv::warpAffine(grid, out, m, frame, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  return out;
}

// Vignetting and white balance, one map for the video.
cv::Mat lens_map(const Plan& plan, cv::Size fs) {
  cv::Mat lens(fs, CV_32FC3);
  const double cx = 0.5 * fs.width, cy = 0.5 * fs.height, rmax2 = cx * cx + cy * cy;
  for (int y = 0; y < fs.height; ++y) {
    cv::Vec3f* row = lens.ptr<cv::Vec3f>(y);
    for (int x = 0; x < fs.width; ++x) {
      const double v = 1.0 - plan.vignette * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / rmax2;
      for (int c = 0; c < 3; ++c)
        row[x][c] = static_cast<float>(v * plan.white_balance[c]);
    }
  }
  return lens;
}

// The light gathered over the exposure around time t: CV_32FC3 of the frame size, and the
// homography of the middle sub-frame in `h_mid`.
cv::Mat gather_light(const Plan& plan, const Scene& scene, const RenderOptions& o, double t,
                     cv::Matx33d* h_mid) {
  const cv::Size fs = o.frame;
  const double e = plan.exposure_time;
  // Sub-frame samples over the exposure so camera motion blurs naturally.
  int subs = 1;
  double motion = 0;  // frame pixels moved during the exposure
  if (o.nuisance.motion_blur) {
    const std::vector<cv::Point2d> probe = {{0.5 * fs.width, 0.5 * fs.height},
                                            {0, 0},
                                            {1.0 * fs.width, 0},
                                            {0, 1.0 * fs.height},
                                            {1.0 * fs.width, 1.0 * fs.height}};
    const cv::Matx33d h0 = plane_to_frame(plan.trajectory.at(t - 0.5 * e), fs);
    const cv::Matx33d h1 = plane_to_frame(plan.trajectory.at(t + 0.5 * e), fs);
    const auto world = project(h0.inv(), probe);
    const auto moved = project(h1, world);
    double d = 0;
    for (std::size_t i = 0; i < probe.size(); ++i)
      d = std::max(d, std::hypot(moved[i].x - probe[i].x, moved[i].y - probe[i].y));
    subs = std::max(1, std::min(4, static_cast<int>(std::ceil(d / 5.0))));
    motion = d;
  }
  cv::Mat acc;
  // Moving frames are blurred anyway: their sub-frame samples are drawn at half size.
  const bool half = subs > 1;
  const cv::Size work = half ? cv::Size(fs.width / 2, fs.height / 2) : fs;
  const cv::Matx33d to_work =
      half ? cv::Matx33d(0.5 * work.width / (0.5 * fs.width), 0, -0.25, 0,
                         0.5 * work.height / (0.5 * fs.height), -0.25, 0, 0, 1)
           : cv::Matx33d::eye();
  for (int j = 0; j < subs; ++j) {
    const double ts = subs == 1 ? t : t - 0.5 * e + e * (j + 0.5) / subs;
    const cv::Matx33d h = plane_to_frame(plan.trajectory.at(ts), fs);
    if (j == subs / 2) *h_mid = h;
    cv::Mat img = compose_frame(scene, to_work * h, work);
    draw_dynamic(img, to_work * h, plan, ts);
    if (subs == 1) {
      img.convertTo(acc, CV_32FC3);
    } else if (j == 0) {
      img.convertTo(acc, CV_32FC3, 1.0 / subs);
    } else {
      cv::Mat f;
      img.convertTo(f, CV_32FC3, 1.0 / subs);
      acc += f;
    }
  }
  if (half) {
    // Smooth the steps between the sub-frame copies (their spacing, at half size).
    const double spacing = 0.5 * motion / subs;
    if (spacing > 1.0) cv::GaussianBlur(acc, acc, cv::Size(0, 0), 0.5 * spacing);
    cv::Mat full;
    cv::resize(acc, full, fs, 0, 0, cv::INTER_LINEAR);
    acc = full;
  }
  return acc;
}

void apply_shadows(cv::Mat& acc, const Plan& plan, const cv::Matx33d& hinv, double t) {
  std::vector<std::vector<cv::Point2d>> shapes;
  for (const auto& s : plan.shadows)
    shapes.push_back(s.at(t));
  const cv::Mat tr = world_map(hinv, acc.size(), 6, [&](const cv::Point2d& p) {
    double v = 1;
    for (std::size_t i = 0; i < shapes.size(); ++i)
      v *= plan.shadows[i].transmission(shapes[i], p);
    return v;
  });
  cv::Mat tr3;
  cv::merge(std::vector<cv::Mat>{tr, tr, tr}, tr3);
  cv::multiply(acc, tr3, acc);
}

void add_reflections(cv::Mat& acc, const Plan& plan, const cv::Matx33d& h_mid,
                     const CameraPose& pose, double t) {
  const cv::Size fs = acc.size();
  const cv::Matx33d hinv = h_mid.inv();
  const cv::Point2d off = aim_offset(plan, pose);
  double haze = 0;
  for (const auto& hl : plan.highlights)
    haze += hl.haze * hl.level(t);
  // Reflections live on the glass: evaluate only around the projected dial.
  const auto glass = project(h_mid, plan.dial.outline(24));
  double gx0 = 1e300, gy0 = 1e300, gx1 = -1e300, gy1 = -1e300;
  for (const auto& q : glass)
    gx0 = std::min(gx0, q.x), gy0 = std::min(gy0, q.y), gx1 = std::max(gx1, q.x),
    gy1 = std::max(gy1, q.y);
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(std::max(-1.0, gx0))),
                                          static_cast<int>(std::floor(std::max(-1.0, gy0)))),
                                cv::Point(static_cast<int>(std::ceil(std::min(1e5, gx1))) + 1,
                                          static_cast<int>(std::ceil(std::min(1e5, gy1))) + 1)) &
                       cv::Rect(0, 0, fs.width, fs.height);
  if (roi.width > 2 && roi.height > 2) {
    const cv::Matx33d roi_inv = hinv * cv::Matx33d(1, 0, roi.x, 0, 1, roi.y, 0, 0, 1);
    const cv::Mat add = world_map(roi_inv, roi.size(), 3, [&](const cv::Point2d& p) {
      double v = 0;
      for (const auto& hl : plan.highlights)
        v += hl.value(p, t, off);
      return 255.0 * v;
    });
    cv::Mat add3;
    cv::merge(std::vector<cv::Mat>{add, add, add}, add3);
    cv::Mat dst = acc(roi);
    dst += add3;
  }
  if (haze > 0) acc += cv::Scalar::all(255.0 * haze);
}

// Sensor noise: two banks of unit Gaussian noise, combined with random offsets and weights per
// frame (sensor_readout), so no frame repeats another's noise.
constexpr int kNoisePad = 32;

std::vector<cv::Mat> noise_banks(cv::Size fs, std::uint64_t seed) {
  std::vector<cv::Mat> bank(2);
  for (int i = 0; i < 2; ++i) {
    bank[static_cast<std::size_t>(i)].create(fs.height + kNoisePad, fs.width + kNoisePad, CV_32FC3);
    cv::RNG cv_rng(mix_seed(seed, 100 + static_cast<std::uint64_t>(i)));
    cv_rng.fill(bank[static_cast<std::size_t>(i)], cv::RNG::NORMAL, 0.0, 1.0);
  }
  return bank;
}

// Read noise (amplified when the light is low) plus shot noise growing with level, rounded and
// clamped to 8 bits.
cv::Mat sensor_readout(const cv::Mat& acc, const Plan& plan, const std::vector<cv::Mat>& bank,
                       double light, Rng& rng) {
  const cv::Size fs = acc.size();
  const double hs = fs.height / 360.0;
  const int pad = kNoisePad;
  const double gain = 1.0 / std::sqrt(light);
  const cv::Rect r0(rng.integer(0, pad - 1), rng.integer(0, pad - 1), fs.width, fs.height);
  const cv::Rect r1(rng.integer(0, pad - 1), rng.integer(0, pad - 1), fs.width, fs.height);
  const float w0 = static_cast<float>(rng.uniform(0.3, 0.95));
  const float w1 = std::sqrt(1.0f - w0 * w0);
  const float read = static_cast<float>(plan.read_noise * gain * hs);
  const float shot = static_cast<float>(plan.shot_noise);
  // One pass: value + (read + shot * value) * noise, rounded and clamped to 8 bits.
  cv::Mat out(fs, CV_8UC3);
  for (int y = 0; y < fs.height; ++y) {
    const float* a = acc.ptr<float>(y);
    const float* n0 = bank[0].ptr<float>(y + r0.y) + 3 * r0.x;
    const float* n1 = bank[1].ptr<float>(y + r1.y) + 3 * r1.x;
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < 3 * fs.width; ++x) {
      const float v = a[x] + (read + shot * a[x]) * (w0 * n0[x] + w1 * n1[x]);
      o[x] = static_cast<uchar>(v <= 0.0f ? 0.0f : (v >= 255.0f ? 255.0f : v + 0.5f));
    }
  }
  return out;
}

}  // namespace

std::vector<cv::Mat> render_frames(const Plan& plan, const Scene& scene, const RenderOptions& o,
                                   std::uint64_t seed) {
  const cv::Size fs = o.frame;
  const int n = o.frames();
  std::vector<cv::Mat> frames;
  frames.reserve(static_cast<std::size_t>(n));
  Rng rng(seed);
  const cv::Mat lens = lens_map(plan, fs);
  const std::vector<cv::Mat> bank = noise_banks(fs, seed);
  std::vector<int> jpeg = {cv::IMWRITE_JPEG_QUALITY, plan.jpeg_quality};
  std::vector<uchar> buffer;
  for (int k = 0; k < n; ++k) {
    const double t = k / o.fps;
    cv::Matx33d h_mid;
    cv::Mat acc = gather_light(plan, scene, o, t, &h_mid);
    const CameraPose pose = plan.trajectory.at(t);
    if (!plan.shadows.empty()) apply_shadows(acc, plan, h_mid.inv(), t);
    double exposure = plan.exposure0;
    for (const auto& d : plan.exposure_drift)
      exposure *= 1.0 + d.at(t);
    const double light = plan.low_light.light(t);
    cv::multiply(acc, lens, acc, exposure * light);
    if (!plan.highlights.empty()) add_reflections(acc, plan, h_mid, pose, t);
    if (light < 0.999) {
      // Dim light: colour fades a little.
      cv::Mat grey;
      cv::cvtColor(acc, grey, cv::COLOR_BGR2GRAY);
      cv::Mat grey3;
      cv::merge(std::vector<cv::Mat>{grey, grey, grey}, grey3);
      cv::addWeighted(acc, 1.0 - 0.35 * (1 - light), grey3, 0.35 * (1 - light), 0, acc);
    }
    const double af = focus_sigma_px(plan, t, fs.height);
    const double blur = plan.blur.sigma_px(t, fs.height);
    if (plan.blur.kind == BlurModel::kMotion) {
      apply_blur(acc, BlurModel::kMotion, blur, plan.blur.angle);
      apply_blur(acc, BlurModel::kDefocus, af, 0);
    } else {
      apply_blur(acc, BlurModel::kDefocus, std::sqrt(blur * blur + af * af), 0);
    }
    cv::Mat out = sensor_readout(acc, plan, bank, light, rng);
    if (plan.jpeg_quality > 0) {
      cv::imencode(".jpg", out, buffer, jpeg);
      out = cv::imdecode(buffer, cv::IMREAD_COLOR);
    }
    frames.push_back(out);
  }
  return frames;
}

}  // namespace wmfc::synth

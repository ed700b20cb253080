// The renderer: each scenario's ground truth, the pixels that go with it, determinism and
// photo-backed framing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "simulator/camera.h"
#include "simulator/renderer.h"
#include "simulator/trajectory.h"
#include "tests/simulator/temp_dir.h"
#include "tests/simulator/video_spec.h"

namespace wmfc::synth {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;
using testing::video_spec;

RenderOptions micro() {
  RenderOptions o;
  o.frame = {320, 180};
  o.fps = 10;
  o.duration_s = 3;
  return o;
}

double centre_offset(const FrameTruth& f, cv::Size size) {
  return std::hypot(f.dial_center.x - 0.5 * size.width, f.dial_center.y - 0.5 * size.height) /
         size.height;
}

// Mean grey level inside a circle (or an annulus from r0 to r1) of a frame.
double mean_in(const cv::Mat& frame, cv::Point2d c, double r0, double r1) {
  cv::Mat grey;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  cv::Mat mask(frame.size(), CV_8U, cv::Scalar(0));
  cv::circle(mask, c, static_cast<int>(r1), cv::Scalar(255), cv::FILLED);
  if (r0 > 0) cv::circle(mask, c, static_cast<int>(r0), cv::Scalar(0), cv::FILLED);
  return cv::mean(grey, mask)[0];
}

double sharpness(const cv::Mat& frame, cv::Point2d c, double r) {
  cv::Mat grey, lap;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  cv::Laplacian(grey, lap, CV_32F);
  cv::Mat mask(frame.size(), CV_8U, cv::Scalar(0));
  cv::circle(mask, c, static_cast<int>(r), cv::Scalar(255), cv::FILLED);
  cv::Scalar mean, sd;
  cv::meanStdDev(lap, mean, sd, mask);
  return sd[0];
}

TEST(SynthTrajectory, EaseIsMinimumJerk) {
  EXPECT_DOUBLE_EQ(ease(0), 0);
  EXPECT_DOUBLE_EQ(ease(1), 1);
  EXPECT_DOUBLE_EQ(ease(0.5), 0.5);
  EXPECT_NEAR(ease(0.25), 10 * std::pow(0.25, 3) - 15 * std::pow(0.25, 4) + 6 * std::pow(0.25, 5),
              1e-15);
  EXPECT_DOUBLE_EQ(ease(-1), 0);
  EXPECT_DOUBLE_EQ(ease(2), 1);
}

TEST(SynthCamera, FrontalCameraMapsThePlaneLikeAPinhole) {
  CameraPose pose;
  pose.position = {0, 0, -1000};
  pose.focal = 500;
  const cv::Matx33d h = plane_to_frame(pose, {640, 360});
  const cv::Point2d c = project(h, cv::Point2d(0, 0));
  EXPECT_NEAR(c.x, 320, 1e-9);
  EXPECT_NEAR(c.y, 180, 1e-9);
  const cv::Point2d p = project(h, cv::Point2d(100, -50));
  EXPECT_NEAR(p.x, 320 + 50, 1e-9);  // f * X / Z
  EXPECT_NEAR(p.y, 180 - 25, 1e-9);
  pose.pan = 0.1;  // looking right moves the origin left in the frame
  EXPECT_LT(project(plane_to_frame(pose, {640, 360}), cv::Point2d(0, 0)).x, 320);
  std::vector<cv::Point2d> corners;
  ASSERT_TRUE(frame_footprint(pose, {640, 360}, &corners));
  pose.tilt = -1.6;  // looking away from the wall
  EXPECT_FALSE(frame_footprint(pose, {640, 360}, &corners));
}

// The ground truth of each scenario shows what the issue asks of it, for several seeds.
TEST(SynthRender, EveryScenarioShowsItsProblemAndNothingElse) {
  const RenderOptions o = micro();
  const OnsetRules& r = o.onset;
  for (int i = 0; i < 8; ++i) {
    const Scenario s = static_cast<Scenario>(i);
    for (std::uint64_t seed : {11u, 12u, 13u}) {
      SCOPED_TRACE(std::string(to_string(s)) + " seed " + std::to_string(seed));
      const RenderedVideo v =
          render_video(video_spec(s, seed, 0.1 * seed - 1.0), o, nullptr, false);
      ASSERT_EQ(static_cast<int>(v.truth.size()), o.frames());
      EXPECT_TRUE(v.frames.empty());
      const FrameTruth& last = v.truth.back();
      // onset_s is inside the video and is the first frame the rule holds.
      EXPECT_GE(v.onset_s, 0.0);
      EXPECT_LE(v.onset_s, o.duration_s);
      EXPECT_DOUBLE_EQ(v.onset_s, v.onset_frame / o.fps);
      EXPECT_EQ(v.onset_frame, onset_frame(v.truth, s, r, o.frame));
      double max_angle = 0, max_perturbation = 0, max_occluded = 0;
      bool limit = false;
      for (const auto& f : v.truth) {
        max_angle = std::max(max_angle, f.view_angle_deg);
        max_perturbation = std::max(max_perturbation, f.perturbation);
        max_occluded = std::max(max_occluded,
                                std::max(f.occluded_fraction / r.occluded_fraction,
                                         f.needle_occluded_fraction / r.needle_occluded_fraction));
        limit = limit || f.at_limit;
      }
      const bool ood = class_of(s) == VideoClass::kOod;
      if (s != Scenario::kOutOfView) {
        EXPECT_FALSE(limit);
      }
      if (s != Scenario::kWideAngle) {
        EXPECT_LE(max_angle, r.success_max_angle_deg);
      }
      if (s != Scenario::kOcclusion) {
        EXPECT_LT(max_occluded, 1.0);
      }
      if (!ood) {
        EXPECT_LT(max_perturbation, r.ood_strength);
      }
      const bool ends_centred = last.visible_fraction == 1.0 && last.dial_inside &&
                                centre_offset(last, o.frame) <= r.central_fraction &&
                                last.dial_radius >= r.readable_size * o.frame.height;
      switch (s) {
        case Scenario::kSuccess:
          EXPECT_TRUE(ends_centred);
          break;
        case Scenario::kOutOfView:
          EXPECT_TRUE(last.at_limit);
          EXPECT_LT(last.visible_fraction,
                    1.0 - r.hidden_fraction);  // not fully visible at the end
          break;
        case Scenario::kOcclusion:
          EXPECT_TRUE(last.occluded_fraction >= r.occluded_fraction ||
                      last.needle_occluded_fraction >= r.needle_occluded_fraction);
          EXPECT_TRUE(ends_centred);
          break;
        case Scenario::kWideAngle:
          EXPECT_GE(last.view_angle_deg, r.wide_angle_deg);
          EXPECT_GE(last.visible_fraction, r.judge_visible);
          break;
        default:
          EXPECT_GE(last.perturbation, r.ood_strength);  // perturbation present ...
          EXPECT_TRUE(ends_centred);                     // ... on a successful trajectory
      }
    }
  }
}

TEST(SynthRender, OperatorStartsOffTargetAndWide) {
  const RenderOptions o = micro();
  int off = 0, n = 0;
  for (std::uint64_t seed = 20; seed < 30; ++seed) {
    const RenderedVideo v = render_video(video_spec(Scenario::kSuccess, seed), o, nullptr, false);
    const FrameTruth& first = v.truth.front();
    const FrameTruth& last = v.truth.back();
    off += (first.visible_fraction < 1.0 || centre_offset(first, o.frame) > 0.15) ? 1 : 0;
    EXPECT_GT(last.dial_radius, 1.5 * first.dial_radius);  // zoomed in
    EXPECT_GT(v.onset_s, 0.0);
    ++n;
  }
  EXPECT_GE(off, n * 7 / 10);
}

TEST(SynthRender, SeverityDrivesTheScenarioStrength) {
  const RenderOptions o = micro();
  const RenderedVideo subtle =
      render_video(video_spec(Scenario::kWideAngle, 5, 0.0), o, nullptr, false);
  const RenderedVideo severe =
      render_video(video_spec(Scenario::kWideAngle, 5, 1.0), o, nullptr, false);
  EXPECT_NEAR(subtle.truth.back().view_angle_deg, o.onset.wide_angle_deg + 2, 0.5);
  EXPECT_NEAR(severe.truth.back().view_angle_deg, o.wide_angle_max_deg, 0.5);
  const RenderedVideo oov =
      render_video(video_spec(Scenario::kOutOfView, 5, 0.0), o, nullptr, false);
  const RenderedVideo oov1 =
      render_video(video_spec(Scenario::kOutOfView, 5, 1.0), o, nullptr, false);
  EXPECT_GT(oov.truth.back().visible_fraction, oov1.truth.back().visible_fraction + 0.3);
}

TEST(SynthRender, SameSpecSameFramesAndTruth) {
  const RenderOptions o = micro();
  const RenderedVideo a = render_video(video_spec(Scenario::kGlare, 77, 0.5), o, nullptr);
  const RenderedVideo b = render_video(video_spec(Scenario::kGlare, 77, 0.5), o, nullptr);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    ASSERT_EQ(a.frames[k].size(), cv::Size(320, 180));
    EXPECT_EQ(cv::norm(a.frames[k], b.frames[k], cv::NORM_INF), 0.0) << "frame " << k;
  }
  EXPECT_EQ(a.onset_frame, b.onset_frame);
  EXPECT_EQ(a.truth.back().dial_center, b.truth.back().dial_center);
  const RenderedVideo c = render_video(video_spec(Scenario::kGlare, 78, 0.5), o, nullptr);
  EXPECT_GT(cv::norm(a.frames.back(), c.frames.back(), cv::NORM_L1), 0.0);
}

// A success video and an OOD video drawn from the same seed share scene, trajectory and
// nuisances; only the perturbation differs, so the pixels can be compared directly.
TEST(SynthRender, OodPerturbationsShowInThePixels) {
  const RenderOptions o = micro();
  const std::uint64_t seed = 31;
  const RenderedVideo base = render_video(video_spec(Scenario::kSuccess, seed), o, nullptr);
  ASSERT_EQ(base.attempts, 1);
  const FrameTruth& f = base.truth.back();
  const cv::Mat& b = base.frames.back();
  auto render = [&](Scenario s) {
    RenderedVideo v = render_video(video_spec(s, seed, 0.6), o, nullptr);
    EXPECT_EQ(v.attempts, 1) << to_string(s);
    EXPECT_EQ(v.truth.back().dial_center, f.dial_center) << to_string(s);  // same trajectory
    return v;
  };
  const RenderedVideo dark = render(Scenario::kLowLight);
  EXPECT_LT(cv::mean(dark.frames.back())[1], 0.8 * cv::mean(b)[1]);
  const RenderedVideo blur = render(Scenario::kBlur);
  EXPECT_LT(sharpness(blur.frames.back(), f.dial_center, 0.8 * f.dial_radius),
            0.7 * sharpness(b, f.dial_center, 0.8 * f.dial_radius));
  const RenderedVideo glare = render(Scenario::kGlare);
  EXPECT_GT(mean_in(glare.frames.back(), f.dial_center, 0, 0.85 * f.dial_radius),
            mean_in(b, f.dial_center, 0, 0.85 * f.dial_radius) + 10);
  const RenderedVideo shadow = render(Scenario::kShadow);
  EXPECT_LT(mean_in(shadow.frames.back(), f.dial_center, 0, 0.85 * f.dial_radius),
            mean_in(b, f.dial_center, 0, 0.85 * f.dial_radius) - 10);
  // An occluder changes the dial's pixels where the ground truth says the dial is covered.
  const RenderedVideo occ = render(Scenario::kOcclusion);
  cv::Mat diff;
  cv::absdiff(occ.frames.back(), b, diff);
  EXPECT_GT(cv::mean(diff,
                     [&] {
                       cv::Mat m(b.size(), CV_8U, cv::Scalar(0));
                       cv::circle(m, f.dial_center, static_cast<int>(f.dial_radius),
                                  cv::Scalar(255), cv::FILLED);
                       return m;
                     }())[0],
            8.0 * occ.truth.back().occluded_fraction);
}

// Photo-backed scenes look at the annotated dial: a bright disc on a dark photo must end up
// where the ground truth puts the dial.
TEST(SynthRender, PhotoBackedSceneCropsAroundTheAnnotatedDial) {
  TempDir dir;
  const cv::Size size(1024, 768);
  cv::Mat photo(size, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::RNG rng(5);
  cv::Mat noise(size, CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 25);
  photo += noise;
  const cv::Point centre(430, 400);
  const int radius = 90;
  cv::circle(photo, centre, radius, cv::Scalar(235, 235, 235), cv::FILLED, cv::LINE_AA);
  // A needle, so that the reader has a reference reading and the photo can back a success.
  cv::line(photo, centre, centre + cv::Point(55, -32), cv::Scalar(20, 20, 20), 5, cv::LINE_AA);
  cv::imwrite((dir.path / "g.png").string(), photo);
  std::ofstream(dir.path / "dials.csv") << "file,cx,cy,r\ng.png,430,400,90\n";
  const PhotoLibrary lib = load_photo_library(dir.path, dir.path / "dials.csv");
  ASSERT_NEAR(lib.photos.front().needle_angle_deg, 360 - std::atan2(32, 55) * 180 / M_PI, 2.0);
  RenderOptions o = micro();
  o.nuisance.minor_occluder_rate = 0;
  o.nuisance.background_shadow_rate = 0;
  o.nuisance.mild_condition_rate = 0;
  for (std::uint64_t seed : {3u, 4u}) {
    VideoSpec s = video_spec(Scenario::kSuccess, seed);
    s.photo_backed = true;
    const RenderedVideo v = render_video(s, o, &lib);
    ASSERT_TRUE(v.photo);
    EXPECT_EQ(v.scene, "g.png");
    const FrameTruth& f = v.truth.back();
    EXPECT_LE(centre_offset(f, o.frame), o.onset.central_fraction);
    EXPECT_GT(mean_in(v.frames.back(), f.dial_center, 0, 0.7 * f.dial_radius), 170);
    EXPECT_LT(mean_in(v.frames.back(), f.dial_center, 1.25 * f.dial_radius, 1.45 * f.dial_radius),
              90);
    EXPECT_DOUBLE_EQ(f.view_angle_deg, 0.0);  // a circle: the photo looks straight at it
  }
}

}  // namespace
}  // namespace wmfc::synth

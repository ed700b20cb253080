// Readability: the gauge reader on rendered frames against the ground truth, the label rule,
// and the per-frame ground-truth CSV that carries what a reader is checked against.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/errors.h"
#include "simulator/dataset.h"
#include "simulator/options.h"
#include "simulator/readability.h"
#include "simulator/renderer.h"
#include "tests/simulator/temp_dir.h"
#include "tests/simulator/video_spec.h"

namespace wmfc::synth {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;
using testing::video_spec;

RenderOptions readability_options(bool enforce) {
  RenderOptions o;
  o.frame = {480, 270};
  o.fps = 10;
  o.duration_s = 4;
  o.readability.enforce = enforce;
  return o;
}

TEST(SynthReadability, ProceduralSuccessesReadAtTheirTrueNeedleAngle) {
  // Labels not enforced: what the reader makes of plain successes, measured.
  const RenderOptions o = readability_options(false);
  int read_right = 0, frames = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const RenderedVideo v = render_video(video_spec(Scenario::kSuccess, seed, 0), o, nullptr);
    ASSERT_FALSE(v.frames.empty());
    const FrameTruth& last = v.truth.back();
    EXPECT_FALSE(std::isnan(last.needle_angle_deg));
    EXPECT_GT(last.scale_sweep_deg, 170);
    // The fitted outline is the projected dial: same centre (up to perspective), radius.
    EXPECT_NEAR(last.outline.center.x, last.dial_center.x, 0.03 * last.dial_radius);
    EXPECT_NEAR(last.outline.major(), last.dial_radius, 0.03 * last.dial_radius);
    EXPECT_EQ(v.readability.frames, 10);
    read_right += v.readability.correct;
    frames += v.readability.frames;
    for (double e : v.readability.errors)
      EXPECT_GE(e, 0.0);
  }
  EXPECT_GE(read_right, frames * 8 / 10);
}

TEST(SynthReadability, KnownFailuresCannotBeRead) {
  const RenderOptions o = readability_options(false);
  const RenderedVideo cut = render_video(video_spec(Scenario::kOutOfView, 3, 0.5), o, nullptr);
  const FrameReading a = read_frame(cut.frames.back(), cut.truth.back(), o.readability);
  EXPECT_FALSE(a.correct);
  EXPECT_EQ(a.reading.refusal, reading::Refusal::kDialCut);
  const RenderedVideo wide = render_video(video_spec(Scenario::kWideAngle, 3, 0.5), o, nullptr);
  const FrameReading b = read_frame(wide.frames.back(), wide.truth.back(), o.readability);
  EXPECT_EQ(b.reading.refusal, reading::Refusal::kTooOblique);
  EXPECT_FALSE(label_agrees(VideoClass::kSuccess, wide.readability, o.readability));
  EXPECT_TRUE(label_agrees(VideoClass::kFailure, wide.readability, o.readability));
}

TEST(SynthReadability, EnforcedLabelsAgreeWithTheReader) {
  const RenderOptions o = readability_options(true);
  for (Scenario s :
       {Scenario::kSuccess, Scenario::kOcclusion, Scenario::kShadow, Scenario::kLowLight}) {
    SCOPED_TRACE(to_string(s));
    const RenderedVideo v = render_video(video_spec(s, 21, 0.4), o, nullptr);
    EXPECT_TRUE(label_agrees(class_of(s), v.readability, o.readability));
    EXPECT_LE(v.label_redraws, v.attempts - 1);
  }
}

TEST(SynthReadability, LabelRuleAndWindow) {
  ReadabilityOptions o;
  VideoReadability r;
  r.frames = 10;
  r.correct = 8;
  r.last_correct = true;
  EXPECT_TRUE(label_agrees(VideoClass::kSuccess, r, o));
  EXPECT_FALSE(label_agrees(VideoClass::kOod, r, o));
  r.last_correct = false;  // the last frame must read right for a success
  EXPECT_FALSE(label_agrees(VideoClass::kSuccess, r, o));
  r.correct = 2;
  EXPECT_TRUE(label_agrees(VideoClass::kFailure, r, o));
  r.correct = 3;
  EXPECT_FALSE(label_agrees(VideoClass::kFailure, r, o));
  EXPECT_FALSE(label_agrees(VideoClass::kSuccess, VideoReadability{}, o));  // nothing read
  EXPECT_EQ(readability_window_start(100, 20, 10, o), 90);                  // the last second
  EXPECT_EQ(readability_window_start(100, 95, 10, o), 95);                  // ... after the onset
  EXPECT_EQ(readability_window_start(5, 0, 10, o), 0);
}

TEST(SynthReadability, TruthCsvRoundTripsAndBadRowsAreNamed) {
  TempDir dir;
  SynthOptions o;
  o.scale = "micro";
  o.scales = default_scales();
  o.failure_scenarios = {Scenario::kOutOfView};
  o.ood_scenarios = {Scenario::kGlare};
  o.regime = Regime::kNewScenes;  // the videos whose final seconds the numbers below are of
  generate_dataset(o, dir.path / "d", 2);
  const std::vector<FrameTruth> truth = read_truth_csv(dir.path / "d/truth/v000.csv");
  ASSERT_EQ(truth.size(), 20u);
  EXPECT_DOUBLE_EQ(truth[3].t, 0.3);
  EXPECT_GT(truth.back().outline.rx, 0);
  EXPECT_FALSE(std::isnan(truth.back().needle_angle_deg));

  const DatasetReadability stored = measure_dataset_readability(
      dir.path / "d/manifest.yaml", o.render_for_scale().readability, 2);
  ASSERT_EQ(stored.videos.size(), 9u);
  EXPECT_EQ(stored.scenarios.front(), "success");
  EXPECT_EQ(stored.by_scenario.at("success").videos, 4);
  EXPECT_EQ(stored.videos[0].readability.frames, 10);

  const fs::path bad = dir.path / "bad.csv";
  const std::string header = std::string(
      "frame,t,visible_fraction,occluded_fraction,needle_occluded_fraction,view_angle_deg,"
      "perturbation,dial_x,dial_y,dial_radius,dial_inside,at_limit,outline_x,outline_y,outline_rx,"
      "outline_ry,outline_angle_deg,needle_angle_deg,scale_sweep_deg\n");
  const std::string row = "0,0,1,0,0,0,0,10,10,5,1,0,10,10,5,5,0,nan,270\n";
  auto error_of = [&](const std::string& text) {
    std::ofstream(bad) << text;
    try {
      read_truth_csv(bad);
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_TRUE(std::isnan(read_truth_csv([&] {
                           std::ofstream(bad) << header << row;
                           return bad;
                         }())[0]
                             .needle_angle_deg));
  EXPECT_EQ(error_of("frame,t\n"),
            bad.string() + ":1: header must be '" + header.substr(0, header.size() - 1) + "'");
  EXPECT_EQ(error_of(header + "0,0,1\n"), bad.string() + ":2: expected 19 fields, got 3");
  EXPECT_EQ(error_of(header + "0,x,1,0,0,0,0,10,10,5,1,0,10,10,5,5,0,0,270\n"),
            bad.string() + ":2: 'x' is not a number");
  EXPECT_EQ(error_of(header + row + row), bad.string() + ":3: frame 0 out of order (expected 1)");
  EXPECT_EQ(error_of(header + "0,0,1,0,0,0,0,10,10,5,1,0,10,10,0,5,0,0,270\n"),
            bad.string() + ":2: outline radii and scale sweep must be > 0");
  EXPECT_EQ(error_of(header), bad.string() + ": no frames");
  EXPECT_EQ(error_of(""),
            bad.string() + ":1: header must be '" + header.substr(0, header.size() - 1) + "'");
}

}  // namespace
}  // namespace wmfc::synth

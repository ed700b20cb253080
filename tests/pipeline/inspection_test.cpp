// The embeddable detector (pipeline/inspection.h) against the offline path: the same scores pair
// by pair and the decision DecisionFunction::decide gives, from frames pushed as cv::Mat and as
// raw BGR bytes.
#include "pipeline/inspection.h"

#include <gtest/gtest.h>

#include <thread>

#include "tests/pipeline/live_fixture.h"

namespace {

using wmfc::test::error_of;
using wmfc::test::fixture_frames;
using wmfc::test::LiveFixture;

TEST(Inspection, PushedFramesReachTheOfflineDecisionAtTheSameFrame) {
  LiveFixture fixture;
  const std::vector<cv::Mat> frames = fixture_frames(12);
  const auto midway = fixture.write_midway_bands("mid.json", frames);
  const std::vector<double>& s = midway.success;
  const std::vector<double>& f = midway.failure;
  const auto& bands = midway.file;
  const wmfc::VideoDecision& expected = midway.expected;
  ASSERT_TRUE(expected.detection.fired());

  const wmfc::Detector detector = wmfc::Detector::load(bands);
  EXPECT_EQ(detector.width(), 64);
  EXPECT_EQ(detector.height(), 32);
  // Two inspections at once on one detector, one from cv::Mat frames, one from raw bytes.
  std::vector<wmfc::PairResult> from_mat, from_bytes;
  std::thread other([&] {
    wmfc::Inspection inspection = detector.inspect(10);
    for (const cv::Mat& frame : frames) {
      if (auto pair = inspection.push_bgr(frame.data, frame.cols, frame.rows, frame.step[0])) {
        from_bytes.push_back(*pair);
      }
    }
  });
  wmfc::Inspection inspection = detector.inspect(10);
  EXPECT_EQ(inspection.push(frames[0]), std::nullopt);  // the first frame completes no pair
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const std::optional<wmfc::PairResult> pair = inspection.push(frames[i]);
    ASSERT_TRUE(pair.has_value());
    from_mat.push_back(*pair);
  }
  other.join();
  ASSERT_EQ(from_mat.size(), 11u);
  ASSERT_EQ(from_bytes.size(), 11u);
  for (std::size_t t = 0; t < 11; ++t) {
    const wmfc::PairResult& p = from_mat[t];
    EXPECT_EQ(p.pair, static_cast<std::int64_t>(t));
    EXPECT_EQ(p.frame, static_cast<std::int64_t>(t + 1));
    EXPECT_NEAR(p.seconds, 0.1 * static_cast<double>(t + 1), 1e-12);
    EXPECT_NEAR(p.score_success, s[t], 1e-5 * (1 + s[t]));
    EXPECT_NEAR(p.score_failure, f[t], 1e-5 * (1 + f[t]));
    const bool decided = static_cast<std::int64_t>(t) >= expected.detection.pair;
    EXPECT_EQ(p.state == "pending", !decided) << p.json;
    EXPECT_EQ(p.action.has_value(), decided) << p.json;
    EXPECT_GE(p.latency_ms, 0.0);
    EXPECT_EQ(p.json.at("pair"), t);
    EXPECT_EQ(from_bytes[t].score_success, p.score_success);  // same frames, same scores
    EXPECT_EQ(from_bytes[t].state, p.state);
  }
  const wmfc::InspectionResult result = inspection.finish();
  EXPECT_EQ(result.decision, wmfc::to_string(expected.at_end));
  EXPECT_EQ(result.action, wmfc::to_string(wmfc::action_for(expected.at_end)));
  EXPECT_EQ(result.undecided, expected.undecided);
  EXPECT_EQ(result.frames, 12);
  EXPECT_EQ(result.pairs, 11);
  EXPECT_EQ(result.json.at("event"), "final");
  EXPECT_EQ(result.json.at("decision"), result.decision);
}

TEST(Inspection, BadFramesAndOptionsAreErrorsNamingTheProblem) {
  LiveFixture fixture;
  const auto bands = fixture.write_bands("bands.json", 0.0, 1e9);
  EXPECT_EQ(error_of([&] {
              wmfc::Detector::load(bands, {"latent_pred_error", 1.5});
            }),
            "quantile: must be in (0, 1], got 1.5");
  const wmfc::Detector detector = wmfc::Detector::load(bands);
  EXPECT_EQ(error_of([&] { detector.inspect(0); }), "frame rate: must be > 0, got 0");
  wmfc::Inspection inspection = detector.inspect(10);
  EXPECT_EQ(error_of([&] { inspection.finish(); }),
            "live classification needs at least two kept frames, got 0");
  inspection.push(fixture_frames(1, 96, 48).front());
  EXPECT_EQ(error_of([&] { inspection.push(fixture_frames(1, 64, 32).front()); }),
            "frame 1 is 64x32, but the inspection began with 96x48 frames; one inspection has "
            "one resolution");
  const std::uint8_t pixel[3] = {0, 0, 0};
  EXPECT_EQ(error_of([&] { inspection.push_bgr(pixel, 4, 1, 6); }),
            "raw frame 1: stride 6 is less than a row of 4 pixels (12 bytes)");
  EXPECT_EQ(error_of([&] { inspection.push_bgr(nullptr, 4, 1); }),
            "raw frame 1: no bytes or an empty size (4x1)");
}

}  // namespace

// The detector found through its bands file: the paths the file records travel with its folder.
#include <gtest/gtest.h>

#include <filesystem>

#include "calibration/bands.h"
#include "calibration/scores.h"
#include "core/video.h"
#include "pipeline/detector.h"
#include "pipeline/live.h"
#include "tests/eval/live_frames.h"
#include "tests/pipeline/live_fixture.h"

namespace fs = std::filesystem;
using wmfc::test::kMetric;
using wmfc::test::LiveFixture;
using wmfc::test::TempDir;

namespace {

// Puts a folder back where it was and the working directory back, whatever the test did.
struct Restore {
  fs::path from, to, cwd = fs::current_path();
  ~Restore() {
    fs::current_path(cwd);
    if (fs::exists(from)) fs::rename(from, to);
  }
};

}  // namespace

TEST(Detector, BandsFileFindsItsModelsAfterTheRunFolderIsCopiedElsewhere) {
  LiveFixture f;
  wmfc::Bands bands = wmfc::read_bands(f.write_bands("bands.json", 1.0, 1.0));
  bands.experiment = f.experiment.config.resolved_yaml_relative_to(f.dir);
  bands.experiment_paths_relative = true;
  wmfc::write_bands(bands, f.dir / "bands.json");
  EXPECT_NE(bands.experiment.find("checkpoint: tok/tokenizer.pt"), std::string::npos)
      << bands.experiment;

  // Copied to "the robot", the original moved away, started from another working directory.
  TempDir robot;
  fs::copy(f.dir, robot.path / "run", fs::copy_options::recursive);
  const fs::path aside = f.dir.string() + ".aside";
  fs::rename(f.dir, aside);
  Restore restore{aside, f.dir};
  fs::current_path(robot.path.parent_path());

  const fs::path copied = robot.path / "run/bands.json";
  const wmfc::Bands read = wmfc::read_bands(copied);
  EXPECT_TRUE(read.experiment_paths_relative);
  const wmfc::Experiment e = wmfc::experiment_of(read);
  EXPECT_EQ(e.tokenizer.checkpoint, robot.path / "run/tok/tokenizer.pt");
  EXPECT_EQ(e.calibration.success_run, robot.path / "run/success");
  const wmfc::DetectorParts detector = wmfc::load_detector_parts(copied, {kMetric, 0.9});
  EXPECT_EQ(detector.width, 64);
  EXPECT_EQ(detector.height, 32);
}

TEST(Detector, BandsFileWithAnUnknownPathBaseIsRefused) {
  LiveFixture f;
  const fs::path file = f.write_bands("bands.json", 1.0, 1.0);
  std::string text = wmfc::test::read_file(file);
  text.insert(text.find('{') + 1, "\"experiment_paths\": \"somewhere\", ");
  f.tmp.write("bands.json", text);
  EXPECT_EQ(wmfc::test::error_of([&] { wmfc::read_bands(file); }),
            file.string() + ": experiment_paths: must be 'relative_to_bands_file'");
}

TEST(Detector, ScoringConfigHashFollowsTheScoringOptionsNotPathsOrLevels) {
  LiveFixture f;
  const auto hash = [&](const std::vector<std::string>& overrides) {
    return wmfc::scoring_config_hash(wmfc::load_experiment(f.config, overrides));
  };
  const std::string base = hash({});
  EXPECT_EQ(base, wmfc::scoring_config_hash(f.experiment));
  // What scores are computed from: each changes the hash, so older bands are refused.
  for (const char* option :
       {"calibration.latent_std_window=3", "loss.mse_weight=2", "data.skip=2",
        "world_model.history=2", "calibration.test=two_sided",
        "calibration.tokenizer_precision=float32", "calibration.reader_resolution=source"}) {
    EXPECT_NE(hash({option}), base) << option;
  }
  // Where files lie, how training ran, and the levels written into the bands: the same scores.
  for (const char* option :
       {"data.manifest=/elsewhere/manifest.yaml", "calibration.bands=b.json",
        "calibration.success_run=/runs/s", "tokenizer.checkpoint=/t.pt", "cache.dir=/c",
        "train.epochs=3", "eval.out=/e", "calibration.quantiles=[0.5]"}) {
    EXPECT_EQ(hash({option}), base) << option;
  }
}

namespace {

// A manifest entry for `frames`, written as f.dir/v.avi at 10 fps.
wmfc::ManifestEntry video_of(const LiveFixture& f, const std::vector<cv::Mat>& frames) {
  wmfc::ManifestEntry video;
  video.id = "v";
  video.path = f.dir / "v.avi";
  video.fps = 10;
  wmfc::write_video(video.path, frames, 10.0);
  return video;
}

}  // namespace

TEST(Detector, ColdCacheHandsTheFramesItDecodedWhichAreTheFramesAWarmCacheReads) {
  LiveFixture f;
  const wmfc::ManifestEntry video = video_of(f, wmfc::test::fixture_frames(6));
  const auto tokenizer = wmfc::load_tokenizer(f.experiment.tokenizer);
  wmfc::LatentCache cache(f.experiment.cache, tokenizer, f.experiment.data.read_options());
  ASSERT_EQ(cache.status(video), wmfc::CacheStatus::kMissing);
  const wmfc::ScoringVideo cold =
      wmfc::load_scoring_video(video, cache, f.experiment.data, true, true);
  ASSERT_EQ(cache.status(video), wmfc::CacheStatus::kHit);
  const wmfc::ScoringVideo warm =
      wmfc::load_scoring_video(video, cache, f.experiment.data, true, true);
  EXPECT_EQ(cold.frames.sizes(), (std::vector<std::int64_t>{6, 3, 32, 64}));
  EXPECT_TRUE(torch::equal(cold.frames, warm.frames));
  EXPECT_TRUE(torch::equal(cold.features, warm.features));
  EXPECT_TRUE(torch::equal(cold.latents, warm.latents));
}

TEST(Detector, TheReaderReadsTheFramesAtTheModelsResolutionOrTheVideosOwn) {
  LiveFixture f;
  std::vector<cv::Mat> gauges;  // 128x96; the data resolution is 64x32
  for (int t = 0; t < 6; ++t)
    gauges.push_back(wmfc::test::gauge_frame(t == 3 ? -1.0 : 50.0 * t));
  const wmfc::ManifestEntry video = video_of(f, gauges);
  const auto tokenizer = wmfc::load_tokenizer(f.experiment.tokenizer);
  wmfc::LatentCache cache(f.experiment.cache, tokenizer, f.experiment.data.read_options());
  const wmfc::ScoringVideo none =
      wmfc::load_scoring_video(video, cache, f.experiment.data, false, false);
  EXPECT_TRUE(none.readings.empty());
  const wmfc::ScoringVideo model = wmfc::load_scoring_video(video, cache, f.experiment.data, true,
                                                            false, wmfc::ReaderResolution::kModel);
  const wmfc::ScoringVideo source = wmfc::load_scoring_video(
      video, cache, f.experiment.data, false, false, wmfc::ReaderResolution::kSource);
  EXPECT_EQ(model.frames.sizes(), (std::vector<std::int64_t>{6, 3, 32, 64}));  // read from these
  EXPECT_EQ(model.readings, wmfc::reader_scores(model.frames));
  EXPECT_FALSE(source.frames.defined());
  const std::vector<cv::Mat> decoded = wmfc::read_video(video.path).frames;
  ASSERT_EQ(decoded.front().size(), cv::Size(128, 96));
  EXPECT_EQ(source.readings, wmfc::reader_scores(decoded));
  EXPECT_NE(source.readings, model.readings);
  // Every frame of a wall is unreadable at either resolution.
  EXPECT_EQ(source.readings[3], 1.0);
  EXPECT_EQ(model.readings[3], 1.0);
}

// The detector found through its bands file: the paths the file records travel with its folder.
#include <gtest/gtest.h>

#include <filesystem>

#include "calibration/bands.h"
#include "detect/detector.h"
#include "detect/live.h"
#include "tests/detect/live_fixture.h"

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
  const wmfc::LiveDetector detector = wmfc::load_live_detector(copied, kMetric, 0.9);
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

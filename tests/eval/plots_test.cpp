// The plotting scripts on the hand-made result files: they run, and write real PNGs; they take
// the metric labels and the thresholds from wmfc's files and refuse a level those do not hold.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "eval/report.h"

namespace fs = std::filesystem;

namespace {

const fs::path kSource = WMFC_SOURCE_DIR;
const fs::path kData = kSource / "tests/eval/data";
const std::string kLabels = " --labels " + (kData / "accuracy_small.json").string();

bool is_png(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  return in && std::string(magic + 1, 3) == "PNG" && fs::file_size(file) > 10000;
}

int run(const std::string& command) {
  return std::system((command + " >/dev/null").c_str());
}

struct Plots : ::testing::Test {
  fs::path out;
  void SetUp() override {
    if (run("/usr/bin/python3 -c 'import matplotlib'") != 0) {
      GTEST_SKIP() << "python3-matplotlib is not installed (scripts/install_deps.sh installs it)";
    }
    out = fs::temp_directory_path() / ("wmfc-plots-" + std::to_string(::getpid()));
    fs::create_directories(out);
  }
  void TearDown() override { fs::remove_all(out); }
};

}  // namespace

TEST_F(Plots, Distributions) {
  ASSERT_EQ(
      run("/usr/bin/python3 " + (kSource / "scripts/plot_distributions.py").string() +
          " --per-video " + (kData / "per_video_small.csv").string() + " --bands " +
          (kData / "bands_small.json").string() + " --quantile 0.9 --out-dir " + out.string() +
          kLabels),
      0);
  EXPECT_TRUE(is_png(out / "distributions.png"));
  EXPECT_TRUE(is_png(out / "distributions_latent_pred_error.png"));
  EXPECT_TRUE(is_png(out / "distributions_mahalanobis.png"));
}

// The per_video.csv that `wmfc eval` writes today (format version 3) plots as well.
TEST_F(Plots, DistributionsOfTheCurrentFormat) {
  const fs::path csv = out / "per_video.csv";
  wmfc::write_per_video_csv(csv, wmfc::read_per_video_csv(kData / "per_video_small.csv"));
  ASSERT_EQ(run("/usr/bin/python3 " + (kSource / "scripts/plot_distributions.py").string() +
                " --per-video " + csv.string() + " --quantile 0.9 --out-dir " + out.string() +
                kLabels),
            0);
  EXPECT_TRUE(is_png(out / "distributions_mahalanobis.png"));
}

TEST_F(Plots, DetectionBands) {
  const fs::path png = out / "bands.png";
  ASSERT_EQ(run("/usr/bin/python3 " + (kSource / "scripts/plot_detection_bands.py").string() +
                " --frame-scores " + (kData / "frame_scores_small.csv").string() + " --per-video " +
                (kData / "per_video_small.csv").string() +
                " --metric mahalanobis --videos s2 f1 o3 --quantile 0.95 --out " + png.string() +
                kLabels),
            0);
  EXPECT_TRUE(is_png(png));
}

// q = 0.99 is neither evaluated (per_video_small.csv: 0.9, 0.95) nor calibrated
// (bands_small.json: 0.9, 0.95, 1): no threshold is recomputed from the scores.
TEST_F(Plots, RefusesALevelNotRecorded) {
  EXPECT_NE(run("/usr/bin/python3 " + (kSource / "scripts/plot_distributions.py").string() +
                " --per-video " + (kData / "per_video_small.csv").string() + " --bands " +
                (kData / "bands_small.json").string() + " --quantile 0.99 --out-dir " +
                out.string() + kLabels + " 2>/dev/null"),
            0);
  EXPECT_FALSE(fs::exists(out / "distributions.png"));
  EXPECT_NE(run("/usr/bin/python3 " + (kSource / "scripts/plot_detection_bands.py").string() +
                " --frame-scores " + (kData / "frame_scores_small.csv").string() + " --per-video " +
                (kData / "per_video_small.csv").string() + " --bands " +
                (kData / "bands_small.json").string() + " --quantile 0.99 --out " +
                (out / "x.png").string() + kLabels + " 2>/dev/null"),
            0);
  EXPECT_FALSE(fs::exists(out / "x.png"));
}

TEST_F(Plots, RefusesAnUnknownVideo) {
  EXPECT_NE(run("/usr/bin/python3 " + (kSource / "scripts/plot_detection_bands.py").string() +
                " --frame-scores " + (kData / "frame_scores_small.csv").string() + " --per-video " +
                (kData / "per_video_small.csv").string() + " --videos nope --out " +
                (out / "x.png").string() + kLabels + " 2>/dev/null"),
            0);
  EXPECT_FALSE(fs::exists(out / "x.png"));
}

// The `wmfc` binary: help, version, info, and how errors reach the user.
#include <gtest/gtest.h>

#include "tests/cli/run_wmfc.h"
#include "tests/core/test_util.h"

using wmfc::test::run_wmfc;
using wmfc::test::TempDir;

TEST(Cli, VersionAndHelpListEveryDefault) {
  auto version = run_wmfc("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_EQ(version.output.rfind("wmfc ", 0), 0u) << version.output;
  auto help = run_wmfc("train --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("--resume"), std::string::npos) << help.output;
  EXPECT_NE(run_wmfc("--help").output.find("--threads INT:NONNEGATIVE=0"), std::string::npos);
}

TEST(Cli, InfoReportsThreadsAndOpenBlas) {
  auto info = run_wmfc("info --threads 2");
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_NE(info.output.find("threads     2"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("OpenBLAS"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("FFMPEG"), std::string::npos) << info.output;
}

TEST(Cli, BenchMonitorRunsWithTheLiveCommandsOneThread) {
  const std::string tiny =
      "bench monitor --resolution 32x32 --frames 3 --clients 1 --requests 1 --workers 1 "
      "--world-width 8 --world-depth 1";
  auto r = run_wmfc(tiny);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wmfc bench monitor: 1 threads"), std::string::npos) << r.output;
  r = run_wmfc("--threads 2 " + tiny);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wmfc bench monitor: 2 threads"), std::string::npos) << r.output;
}

TEST(Cli, UnknownOptionIsUsageError) {
  auto r = run_wmfc("info --frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("wmfc: error: "), std::string::npos) << r.output;
}

TEST(Cli, BadConfigIsOneLineWithFileLineAndKey) {
  TempDir dir;
  const auto config = dir.write("bad.yaml", "data:\n  manifest: m.yaml\ntrain:\n  lr: -1\n");
  auto r = run_wmfc("train -c " + config.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "wmfc: error: " + config.string() + ":4: train.lr: must be > 0, got -1\n");

  const auto warmup =
      dir.write("warmup.yaml", "data:\n  manifest: m.yaml\ntrain:\n  latent_warmup_epochs: -2\n");
  r = run_wmfc("train -c " + warmup.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "wmfc: error: " + warmup.string() +
                          ":4: train.latent_warmup_epochs: must be in [0, 100000], got -2\n");

  const auto contrast =
      dir.write("contrast.yaml", "data:\n  manifest: m.yaml\ntrain:\n  contrast:\n    weight: 1\n");
  r = run_wmfc("train -c " + contrast.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "wmfc: error: " + contrast.string() +
                          ":5: train.contrast.weight: the contrast term needs train.objective: "
                          "latent (it compares latent errors), got composite\n");

  const auto typo = dir.write("typo.yaml", "data:\n  manifest: m.yaml\ntrian:\n  lr: 1\n");
  r = run_wmfc("train -c " + typo.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "wmfc: error: " + typo.string() + ":3: trian: unknown key\n");
}

TEST(Cli, ConfigShowPrintsTheResolvedConfigurationAndOneKey) {
  TempDir dir;
  dir.write("common.yaml", "data:\n  manifest: data/m.yaml\n  skip: 1\ntrain:\n  epochs: 10\n");
  const auto variant = dir.write(
      "sub/variant.yaml", "base: ../common.yaml\ndata:\n  skip: 5\n  resolution: [128, 64]\n");
  const std::string show = "config show -c " + variant.string();
  // The including file wins, the base's keys stay, a path resolves against the file that set it
  // (absolute: the test's folder is outside the working directory).
  auto r = run_wmfc(show + " --key data.skip");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output, "5\n");
  EXPECT_EQ(run_wmfc(show + " --key train.epochs").output, "10\n");
  EXPECT_EQ(run_wmfc(show + " --key data.resolution").output, "[128, 64]\n");
  EXPECT_EQ(run_wmfc(show + " --key data.manifest").output,
            (dir.path / "data" / "m.yaml").string() + "\n");
  // Overrides apply, defaults are filled in.
  EXPECT_EQ(run_wmfc(show + " --set data.skip=2 --key data.skip").output, "2\n");
  EXPECT_EQ(run_wmfc(show + " --key train.batch_size").output, "32\n");
  r = run_wmfc(show);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("skip: 5"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("batch_size: 32"), std::string::npos) << r.output;
  // A key the configuration does not have is a usage error naming it.
  r = run_wmfc(show + " --key data.skipp");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output, "wmfc: error: data.skipp: not a key of the resolved configuration\n");
}

TEST(Cli, PredictorsRefuseTheTestSplit) {
  TempDir dir;
  const auto config = dir.write("c.yaml", "data:\n  manifest: m.yaml\n");
  auto r = run_wmfc("predictors -c " + config.string() + " --split test");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--split"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("test"), std::string::npos) << r.output;
}

TEST(Cli, MissingManifestIsDataError) {
  auto r = run_wmfc("manifest check /no/such/manifest.yaml");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.output, "wmfc: error: /no/such/manifest.yaml: manifest not found\n");
}

// `manifest check` prints the videos per station and split, and refuses a manifest whose splits
// contradict its declared regime, naming the file and the station.
TEST(Cli, ManifestCheckPrintsStationsAndRefusesAContradictingRegime) {
  TempDir dir;
  dir.write("videos/a.mp4", "not probed");
  auto entry = [](const std::string& id, const std::string& split, const std::string& station) {
    return "  - {id: " + id + ", path: videos/a.mp4, class: success, split: " + split +
           ", fps: 10, onset_s: 0, site: s, station: " + station + "}\n";
  };
  const auto good = dir.write("good.yaml", "regime: site\nvideos:\n" + entry("a", "train", "st01") +
                                               entry("b", "test", "st01"));
  auto r = run_wmfc("manifest check --no-probe " + good.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(good.string() + ": 2 videos, valid, regime site (its splits agree)\n"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("site s: 1 station\n"
                          "station  train    val  calib   test  total\n"
                          "st01         1      0      0      1      2\n"),
            std::string::npos)
      << r.output;
  const auto bad = dir.write("bad.yaml", "regime: site\nvideos:\n" + entry("a", "train", "st01") +
                                             entry("b", "test", "st02"));
  r = run_wmfc("manifest check --no-probe " + bad.string());
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.output, "wmfc: error: " + bad.string() +
                          ": regime site: station st02 (site s) has test videos (b) but none in "
                          "train; every station of a site is seen in training\n");
}

// `wmfc eval` checks its options before it reads the bands, loads a model or scores a video:
// paper.yaml's detection-time table is at 0.95, which `--quantile 0.9 1.0` does not evaluate.
// With one level (`--quantile 0.9`) the table is at that level, so the options pass and the
// command goes on to the (here missing) bands.
TEST(Cli, EvalChecksItsOptionsBeforeAnyWork) {
  const std::string paper = std::string(WMFC_SOURCE_DIR) + "/experiments/paper.yaml";
  const std::string bands = " --set calibration.bands=/no/such/bands.json";
  auto r = run_wmfc("eval -c " + paper + " --quantile 0.9 1.0" + bands);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.output,
            "wmfc: error: eval.detection_quantile = 0.95 is not among the evaluated levels (0.9, "
            "1): add it to --quantile or eval.quantiles, or set --set "
            "eval.detection_quantile=<one of them>\n");
  r = run_wmfc("eval -c " + paper + " --quantile 0.9" + bands);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("/no/such/bands.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("detection-time table at q=0.9, the only level evaluated "
                          "(eval.detection_quantile = 0.95)"),
            std::string::npos)
      << r.output;
}

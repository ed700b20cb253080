// The experiment scripts that rewrite wmfc's files, run on files written by wmfc itself.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "core/artifacts.h"
#include "core/manifest.h"
#include "eval/report.h"
#include "eval/tables.h"
#include "models/latent_cache.h"
#include "tests/core/test_util.h"
#include "training/predictors.h"

namespace fs = std::filesystem;
using wmfc::test::TempDir;

namespace {

void write_manifest(
    const fs::path& folder,
    const std::vector<std::tuple<std::string, wmfc::VideoClass, wmfc::Split>>& rows) {
  wmfc::Manifest m;
  for (const auto& [id, video_class, split] : rows) {
    wmfc::ManifestEntry e;
    e.id = id;
    e.relative_path = "videos/" + id + ".mp4";
    e.video_class = video_class;
    e.split = split;
    e.fps = 10;
    e.onset_s = 2.5;
    // A scenario of each class, as `wmfc synth` writes them.
    e.scenario = video_class == wmfc::VideoClass::kOod       ? "glare"
                 : video_class == wmfc::VideoClass::kSuccess ? "success"
                                                             : "occlusion";
    m.videos.push_back(e);
  }
  fs::create_directories(folder / "videos");
  for (const auto& e : m.videos)
    std::ofstream(folder / e.relative_path) << "";  // a manifest names existing files
  wmfc::save_manifest(m, folder / "manifest.yaml");
}

using PooledVideos = std::map<std::string, std::pair<wmfc::Split, fs::path>>;

// Runs pool_training_videos.py on the data sets `folders` (DATA SELECT [MORE ...]) into `out`
// and reads back each video's split and path by id.
PooledVideos pool_videos(const std::vector<fs::path>& folders, const fs::path& out) {
  std::string command =
      "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) + "/scripts/pool_training_videos.py";
  for (const auto& folder : folders)
    command += " " + folder.string();
  command += " " + out.string() + " 2>/dev/null";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  PooledVideos by_id;
  for (const auto& e : wmfc::load_manifest(out / "manifest.yaml").videos)
    by_id[e.id] = {e.split, e.path};
  return by_id;
}

}  // namespace

TEST(Scripts, PoolTrainingVideosKeepsTheDataAndMovesTheSelectionsOtherSplitsToTrain) {
  using wmfc::Split;
  using wmfc::VideoClass;
  TempDir tmp;
  write_manifest(tmp.path / "paper", {{"v000", VideoClass::kSuccess, Split::kTrain},
                                      {"v001", VideoClass::kFailure, Split::kCalib},
                                      {"v002", VideoClass::kOod, Split::kTest}});
  write_manifest(tmp.path / "select", {{"v000", VideoClass::kSuccess, Split::kVal},
                                       {"v001", VideoClass::kFailure, Split::kCalib},
                                       {"v002", VideoClass::kOod, Split::kTest},
                                       {"v003", VideoClass::kFailure, Split::kTrain}});
  const PooledVideos by_id =
      pool_videos({tmp.path / "paper", tmp.path / "select"}, tmp.path / "pooled");
  const PooledVideos expected = {
      {"v000", {Split::kTrain, tmp.path / "pooled/data/videos/v000.mp4"}},
      {"v001", {Split::kCalib, tmp.path / "pooled/data/videos/v001.mp4"}},
      {"v002", {Split::kTest, tmp.path / "pooled/data/videos/v002.mp4"}},
      {"select_v000", {Split::kTrain, tmp.path / "pooled/selection/videos/v000.mp4"}},
      {"select_v001", {Split::kTrain, tmp.path / "pooled/selection/videos/v001.mp4"}},
      {"select_v003", {Split::kTrain, tmp.path / "pooled/selection/videos/v003.mp4"}}};
  EXPECT_EQ(by_id, expected);
  // Through the links, the same files as the two data sets'.
  for (const auto& [id, entry] : by_id)
    EXPECT_TRUE(
        fs::equivalent(entry.second, tmp.path / (id.rfind("select_", 0) == 0 ? "select" : "paper") /
                                         "videos" / (id.substr(id.find('v')) + ".mp4")))
        << id;
  EXPECT_EQ(by_id.size(), 6u);  // the selection's test video stays out
}

TEST(Scripts, PoolTrainingVideosTakesFurtherDataSetsThroughLinksOfTheirOwn) {
  using wmfc::Split;
  using wmfc::VideoClass;
  TempDir tmp;
  write_manifest(tmp.path / "paper", {{"v000", VideoClass::kSuccess, Split::kTrain}});
  write_manifest(tmp.path / "select", {{"v000", VideoClass::kFailure, Split::kCalib},
                                       {"v001", VideoClass::kOod, Split::kTest}});
  write_manifest(tmp.path / "more", {{"v000", VideoClass::kSuccess, Split::kVal},
                                     {"v001", VideoClass::kFailure, Split::kTest}});
  const PooledVideos expected = {
      {"v000", {Split::kTrain, tmp.path / "pooled/data/videos/v000.mp4"}},
      {"select_v000", {Split::kTrain, tmp.path / "pooled/selection/videos/v000.mp4"}},
      {"more_v000", {Split::kTrain, tmp.path / "pooled/selection2/videos/v000.mp4"}}};
  EXPECT_EQ(pool_videos({tmp.path / "paper", tmp.path / "select", tmp.path / "more"},
                        tmp.path / "pooled"),
            expected);
  EXPECT_TRUE(fs::equivalent(tmp.path / "pooled/selection2/videos/v000.mp4",
                             tmp.path / "more/videos/v000.mp4"));
}

TEST(Scripts, CoverageCeilingMatchesTheSymmetryAndASimulation) {
  // With as many test as calibration trajectories, "at least k of the test scores are <= the
  // k-th calibration score" has probability 1/2 by symmetry between the two samples. For 20
  // calibration and 40 test trajectories, 10^5 simulated draws (uniform scores, seed 2) give
  // 0.432.
  TempDir tmp;
  const fs::path out = tmp.path / "ceiling.md";
  const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                              "/scripts/coverage_ceiling.py success:45:45 failure:37:37 "
                              "other:20:40 --quantiles 0.9 > " +
                              out.string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const std::string table = wmfc::read_text(out);
  EXPECT_NE(table.find("| success | 45 | 45 | 0.90 | 41 | 0.891 | 0.500 |"), std::string::npos)
      << table;
  EXPECT_NE(table.find("| failure | 37 | 37 | 0.90 | 34 | 0.895 | 0.500 |"), std::string::npos)
      << table;
  EXPECT_NE(table.find("| other | 20 | 40 | 0.90 | 18 | 0.857 | 0.429 |"), std::string::npos)
      << table;
}

namespace {

// A frame_scores.csv of latent_pred_error for both models and the ground truth the script reads
// (frame, time t and the dial's position), 20 frames at 10 fps: second 0 holds pairs ending on
// frames 1-9, second 1 those ending on frames 10-19.
void write_score_files(const fs::path& folder) {
  fs::create_directories(folder / "truth");
  std::ofstream scores(folder / "frame_scores.csv");
  scores << "# wmfc frame_scores format_version 1\nid,class,metric,model,pair,frame,time_s,score\n";
  for (int v = 0; v < 6; ++v) {
    const bool ood = v >= 3;
    const std::string id = "v00" + std::to_string(v);
    std::ofstream truth(folder / "truth" / (id + ".csv"));
    truth << "frame,t,dial_x,dial_y,dial_radius\n";
    for (int frame = 0; frame < 20; ++frame)
      truth << frame << "," << frame / 10.0 << "," << 100 + frame << ",50,20\n";
    for (const char* model : {"success", "failure"}) {
      for (int frame = 1; frame < 20; ++frame) {
        // The OOD videos score higher in the first second and lower in the second.
        const double base = frame < 10 ? (ood ? 2.0 : 1.0) : (ood ? 0.5 : 1.0);
        scores << id << "," << (ood ? "ood" : "success") << ",latent_pred_error," << model << ","
               << frame - 1 << "," << frame << "," << frame / 10.0 << ","
               << base + 0.01 * v + 0.001 * frame << "\n";
      }
    }
  }
}

}  // namespace

TEST(Scripts, AnalyzeScoresGivesTheMinimumAndEachSecondsAurocInTheirDirection) {
  TempDir tmp;
  write_score_files(tmp.path);
  const fs::path out = tmp.path / "analysis.md";
  const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                              "/scripts/analyze_scores.py --frame-scores " +
                              (tmp.path / "frame_scores.csv").string() + " --truth " +
                              (tmp.path / "truth").string() + " --by-second latent_pred_error > " +
                              out.string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const std::string text = wmfc::read_text(out);
  // Aggregations max, q90, mean, median, min: the OOD videos' maxima are all higher, their
  // medians (9 high pairs, 10 low) and minima all lower.
  EXPECT_NE(text.find("| latent_pred_error | success: success vs ood | 1.000 | 1.000 | 1.000 | "
                      "0.000 | 0.000 |"),
            std::string::npos)
      << text;
  // By second: OOD above success in the first, below in the second; no failure videos, so the
  // contrasts that need them have no AUROC.
  EXPECT_NE(text.find("| latent_pred_error | success: success vs ood | 1.00 | 0.00 |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("| latent_pred_error | success: success vs failure | – | – |"),
            std::string::npos)
      << text;
}

TEST(Scripts, AnalyzeScoresNamesATruthFileWithoutTimes) {
  TempDir tmp;
  write_score_files(tmp.path);
  std::ofstream(tmp.path / "truth" / "v000.csv") << "frame,dial_x,dial_y,dial_radius\n0,1,1,20\n"
                                                    "1,2,1,20\n";
  const fs::path err = tmp.path / "stderr.txt";
  const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                              "/scripts/analyze_scores.py --frame-scores " +
                              (tmp.path / "frame_scores.csv").string() + " --truth " +
                              (tmp.path / "truth").string() +
                              " --by-second latent_pred_error > /dev/null 2> " + err.string();
  EXPECT_NE(std::system(command.c_str()), 0) << command;
  EXPECT_NE(wmfc::read_text(err).find((tmp.path / "truth" / "v000.csv").string() +
                                      ": needs a time column t and two frames"),
            std::string::npos)
      << wmfc::read_text(err);
}

namespace {

// A variant folder of scripts/ablation.sh: both models' latent predictor reports on the
// calibration pairs, their training times, and a one-sided accuracy table on each classified set
// (the latent prediction error and the frame-statistics baseline at q = 0.90).
void write_variant(const fs::path& run, int confirm_ood_hits) {
  for (const auto& [model, own, other] :
       {std::tuple{"success", 0.7, 0.8}, std::tuple{"failure", 1.0, 2.5}}) {
    wmfc::PredictorReport report;
    report.model = model;
    report.split = "calib";
    for (const std::string data : {"success", "failure"}) {
      const double ratio = data == model ? own : other;
      wmfc::PredictorRow row;
      row.data = data;
      row.videos = 4;
      row.pairs = 40;
      row.errors[static_cast<std::size_t>(wmfc::Predictor::kPersistence)].latent = 0.01;
      row.errors[static_cast<std::size_t>(wmfc::Predictor::kModel)].latent = 0.01 * ratio;
      report.rows.push_back(row);
    }
    fs::create_directories(run / model);
    wmfc::write_predictor_report(run / model / "predictors_latent_calib.json", report);
    std::ofstream(run / model / "train_seconds.txt") << "100\n";
  }
  for (const auto& [set, ood_hits] :
       {std::pair{"select", 5}, std::pair{"confirm", confirm_ood_hits}}) {
    wmfc::EvalReport report;
    report.quantiles = {0.9};
    report.metrics = {"latent_pred_error", "frame_stats"};
    wmfc::AccuracyTable table;
    table.quantile = 0.9;
    for (const auto& metric : report.metrics) {
      wmfc::AccuracyRow row;
      row.metric = metric;
      row.ood_total = {metric == "frame_stats" ? 8 : ood_hits, 10};
      row.class_total[wmfc::VideoClass::kFailure] = {6, 10};
      row.class_total[wmfc::VideoClass::kSuccess] = {metric == "frame_stats" ? 2 : 7, 10};
      row.ood_by = {row.ood_total, row.ood_total};
      row.undecided = 3;
      row.videos = 30;
      table.rows.push_back(row);
    }
    report.accuracy = {table};
    fs::create_directories(run / "one_sided" / set);
    std::ofstream(run / "one_sided" / set / "accuracy.csv")
        << wmfc::render_table(report, wmfc::ReportTable::kAccuracy, wmfc::TableFormat::kCsv);
  }
}

}  // namespace

TEST(Scripts, AblationTableReadsTheSetItIsAskedFor) {
  TempDir tmp;
  write_variant(tmp.path / "runs" / "v", 9);
  const auto table = [&](const std::string& on) {
    const fs::path out = tmp.path / ("table_" + on + ".md");
    const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                                "/scripts/ablation_table.py" + (on.empty() ? "" : " --on " + on) +
                                " " + (tmp.path / "runs").string() + " v > " + out.string();
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    return wmfc::read_text(out);
  };
  // Success model 0.7 / 0.8 of persistence, failure model 1.0 / 2.5; latent prediction error
  // 50 / 60 / 70 % (mean 60) on the selection set, frame statistics 80 / 60 / 20 (mean 53.3).
  const std::string select = table("");
  EXPECT_NE(select.find("| v | 0.700 / 0.800 | 1.000 / 2.500 | 200 | one-sided | "
                        "50.0 / 60.0 / 70.0 | 3/30 | latent_pred_error (60.0) | 53.3 |"),
            std::string::npos)
      << select;
  EXPECT_EQ(table("select"), select);
  // On the confirmation set the latent prediction error's OOD is 90 %: mean 73.3.
  const std::string confirm = table("confirm");
  EXPECT_NE(confirm.find("| v | 0.700 / 0.800 | 1.000 / 2.500 | 200 | one-sided | "
                         "90.0 / 60.0 / 70.0 | 3/30 | latent_pred_error (73.3) | 53.3 |"),
            std::string::npos)
      << confirm;
}

namespace {

// A latent video whose every frame is the same linear pattern in the dial's own coordinates,
// ((x, y) − dial centre) / dial radius, sampled at the centres of a 16 × 9 grid over a 640 × 360
// frame, plus `drift` × frame: the dial moves by (30, −10) px and grows by 10 % a frame. Bilinear
// resampling reproduces a linear pattern exactly, so the camera's motion explains every change
// but the drift.
void write_moving_dial(const fs::path& root, const std::string& id, double drift) {
  constexpr int kFrames = 4, kChannels = 2, kRows = 9, kCols = 16;
  wmfc::LatentFile file;
  file.video_id = id;
  file.key.tokenizer_hash = "0123456789abcdef";
  file.key.video_hash = id;
  file.key.width = 256;
  file.key.height = 144;
  file.latents = torch::zeros({kFrames, kChannels, kRows, kCols});
  auto z = file.latents.accessor<float, 4>();
  std::ofstream truth(root / "truth" / (id + ".csv"));
  truth << "frame,t,dial_x,dial_y,dial_radius\n";
  for (int t = 0; t < kFrames; ++t) {
    const double cx = 200 + 30 * t, cy = 180 - 10 * t, r = 40 * std::pow(1.1, t);
    truth << t << "," << t / 10.0 << "," << cx << "," << cy << "," << r << "\n";
    for (int i = 0; i < kRows; ++i) {
      for (int j = 0; j < kCols; ++j) {
        const double u = ((j + 0.5) * 40 - cx) / r, v = ((i + 0.5) * 40 - cy) / r;
        z[t][0][i][j] = static_cast<float>(u + 0.5 * v + drift * t);
        z[t][1][i][j] = static_cast<float>(-0.3 * u + v);
      }
    }
  }
  wmfc::write_latent_file(root / "cache" / (id + ".latent"), file);
}

}  // namespace

TEST(Scripts, MotionCompensationStudyExplainsTheCamerasMotionExactly) {
  TempDir tmp;
  fs::create_directories(tmp.path / "truth");
  fs::create_directories(tmp.path / "cache");
  write_manifest(tmp.path, {{"v000", wmfc::VideoClass::kSuccess, wmfc::Split::kTest},
                            {"v001", wmfc::VideoClass::kSuccess, wmfc::Split::kTest},
                            {"v002", wmfc::VideoClass::kOod, wmfc::Split::kTest},
                            {"v003", wmfc::VideoClass::kOod, wmfc::Split::kTest}});
  for (const auto& e : wmfc::load_manifest(tmp.path / "manifest.yaml").videos)
    write_moving_dial(tmp.path, e.id, e.video_class == wmfc::VideoClass::kOod ? 0.2 : 0.0);
  const fs::path out = tmp.path / "study.md";
  const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                              "/scripts/motion_compensation_study.py --manifest " +
                              (tmp.path / "manifest.yaml").string() + " --truth " +
                              (tmp.path / "truth").string() + " --cache " +
                              (tmp.path / "cache").string() + " > " + out.string();
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const std::string text = wmfc::read_text(out);
  // Without drift the moved frame is the next one: nothing of the change is left.
  EXPECT_NE(text.find("| success | success | 2 | 0.000 (0.000–0.000) | 0.000 (0.000–0.000) |"),
            std::string::npos)
      << text;
  // With it, only the drift is left, so the compensated error orders the classes perfectly
  // where the persistence error, mostly motion, need not; no failure videos, no second contrast.
  EXPECT_NE(text.find("| compensated | max | 1.000 | – |"), std::string::npos) << text;
}

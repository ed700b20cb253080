// The experiment scripts that rewrite wmfc's files, run on files written by wmfc itself.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "core/manifest.h"
#include "tests/core/test_util.h"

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
    e.scenario = video_class == wmfc::VideoClass::kOod ? "glare" : "";
    m.videos.push_back(e);
  }
  fs::create_directories(folder / "videos");
  for (const auto& e : m.videos)
    std::ofstream(folder / e.relative_path) << "";  // a manifest names existing files
  wmfc::save_manifest(m, folder / "manifest.yaml");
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
  const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                              "/scripts/pool_training_videos.py " + (tmp.path / "paper").string() +
                              " " + (tmp.path / "select").string() + " " +
                              (tmp.path / "pooled").string() + " 2>/dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;

  const wmfc::Manifest pooled = wmfc::load_manifest(tmp.path / "pooled/manifest.yaml");
  std::map<std::string, std::pair<Split, fs::path>> by_id;
  for (const auto& e : pooled.videos)
    by_id[e.id] = {e.split, e.path};
  const std::map<std::string, std::pair<Split, fs::path>> expected = {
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
  EXPECT_EQ(pooled.videos.size(), 6u);  // the selection's test video stays out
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
  std::ifstream in(out);
  const std::string table((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(table.find("| success | 45 | 45 | 0.90 | 41 | 0.891 | 0.500 |"), std::string::npos)
      << table;
  EXPECT_NE(table.find("| failure | 37 | 37 | 0.90 | 34 | 0.895 | 0.500 |"), std::string::npos)
      << table;
  EXPECT_NE(table.find("| other | 20 | 40 | 0.90 | 18 | 0.857 | 0.429 |"), std::string::npos)
      << table;
}

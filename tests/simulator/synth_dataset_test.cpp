// Whole data sets: counts, determinism, atomic output, and the CLI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/artifacts.h"
#include "core/config.h"
#include "core/errors.h"
#include "core/manifest.h"
#include "core/video.h"
#include "simulator/dataset.h"
#include "simulator/photos.h"
#include "tests/simulator/temp_dir.h"

namespace wmfc::synth {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;

SynthOptions micro_options(const std::string& extra = "") {
  const fs::path config = fs::path(WMFC_SOURCE_DIR) / "experiments/synth.yaml";
  Config c = Config::load(config);
  c.set("synth.scale=micro");
  if (!extra.empty()) c.set(extra);
  SynthOptions o = synth_options_from(c.root());
  c.root().reject_unknown();
  return o;
}

bool leftovers(const fs::path& parent) {
  for (const auto& e : fs::directory_iterator(parent)) {
    if (e.path().filename().string().find(".synth-") != std::string::npos) return true;
  }
  return false;
}

TEST(SynthDataset, MicroScaleIsDeterministicAndComplete) {
  TempDir dir;
  const SynthOptions o = micro_options();
  const DatasetSummary s1 = generate_dataset(o, dir.path / "a", 2, dir.path / "sheet.png");
  const DatasetSummary s2 = generate_dataset(o, dir.path / "b", 1);
  EXPECT_EQ(s1.videos, 9);
  EXPECT_EQ(s1.frames, 9 * 20);
  EXPECT_TRUE(fs::exists(dir.path / "sheet.png"));
  // Same seed → identical manifest, ground truth and video files, whatever the thread count.
  EXPECT_EQ(read_text(dir.path / "a/manifest.yaml"), read_text(dir.path / "b/manifest.yaml"));
  EXPECT_EQ(read_text(dir.path / "a/scenes.csv"), read_text(dir.path / "b/scenes.csv"));
  const Manifest m = load_manifest(dir.path / "a/manifest.yaml", true);
  ASSERT_EQ(m.videos.size(), 9u);
  for (const auto& e : m.videos) {
    SCOPED_TRACE(e.id);
    EXPECT_EQ(read_text(dir.path / "a/truth" / (e.id + ".csv")),
              read_text(dir.path / "b/truth" / (e.id + ".csv")));
    EXPECT_EQ(hash_file(e.path), hash_file(dir.path / "b" / e.relative_path));
    const VideoClip clip = read_video(e.path);
    EXPECT_EQ(clip.frames.size(), 20u);
    EXPECT_EQ(clip.frames.front().size(), cv::Size(320, 180));
    EXPECT_GE(e.onset_s, 0.0);
    EXPECT_LE(e.onset_s, 2.0);
    EXPECT_EQ(e.fps, 10.0);
    EXPECT_FALSE(e.scenario.empty());
    EXPECT_EQ(e.severity < 0, e.video_class == VideoClass::kSuccess);
  }
  EXPECT_EQ(m.select(Split::kTest, VideoClass::kOod).size(), 1u);
  EXPECT_EQ(m.select(Split::kTrain, VideoClass::kFailure).size(), 1u);
  // A different seed gives different videos.
  SynthOptions other = o;
  other.seed = o.seed + 1;
  generate_dataset(other, dir.path / "c", 2);
  EXPECT_NE(hash_file(dir.path / "a/videos/v000.mp4"), hash_file(dir.path / "c/videos/v000.mp4"));
  // An earlier output is replaced as a whole.
  generate_dataset(other, dir.path / "a", 2);
  EXPECT_EQ(read_text(dir.path / "a/manifest.yaml"), read_text(dir.path / "c/manifest.yaml"));
  EXPECT_FALSE(leftovers(dir.path));
}

// Every video of the paper-scale plan (shipped config, photos included) can be drawn and shows
// its scenario; checked on the ground truth only, so it runs in about a second.
TEST(SynthDataset, EveryPaperVideoCanBeDrawn) {
  SynthOptions o = micro_options("synth.scale=paper");
  const auto plan = plan_dataset(o);
  ASSERT_EQ(plan.size(), 257u);
  const PhotoLibrary photos = load_photo_library(o.photos.folder, o.photos.circles);
  const RenderOptions r = o.render_for_scale();
  ASSERT_EQ(r.frame, cv::Size(640, 360));
  int photo = 0, asked = 0, redraws = 0;
  int per_class[3] = {}, photo_class[3] = {};
  for (const auto& p : plan) {
    SCOPED_TRACE(p.spec.id + " " + to_string(p.spec.scenario));
    const RenderedVideo v = render_video(p.spec, r, &photos, false);
    EXPECT_TRUE(scenario_holds(v.truth, p.spec.scenario, r.onset, r.frame));
    EXPECT_GE(v.onset_s, 0.0);
    EXPECT_LE(v.onset_s, r.duration_s);
    photo += v.photo ? 1 : 0;
    asked += p.spec.photo_backed ? 1 : 0;
    redraws += v.attempts - 1;
    ++per_class[static_cast<int>(p.video_class)];
    photo_class[static_cast<int>(p.video_class)] += v.photo ? 1 : 0;
  }
  // No class is told apart by being photo-backed: the shares stay close.
  for (int c = 0; c < 3; ++c) {
    const double share = static_cast<double>(photo_class[c]) / per_class[c];
    EXPECT_GT(share, 0.15) << "class " << c;
    EXPECT_LT(share, 0.40) << "class " << c;
  }
  // 30 % of each class asks for a photo (never wide_angle); most get one.
  EXPECT_EQ(asked, 33 + 28 + 16);
  EXPECT_GT(photo, asked / 2);
  EXPECT_LT(redraws, 3 * 257);
}

TEST(SynthDataset, BadInputLeavesNothingBehind) {
  TempDir dir;
  fs::create_directories(dir.path / "photos");
  SynthOptions o = micro_options("synth.photos.folder=" + (dir.path / "photos").string());
  o.photos.circles = dir.path / "photos/dials.csv";
  try {
    generate_dataset(o, dir.path / "out", 2);
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir.path / "photos").string() + ": photo folder has no dial CSV: " +
                  o.photos.circles.string() + " not found (synth.photos.circles)");
  }
  EXPECT_FALSE(fs::exists(dir.path / "out"));
  EXPECT_FALSE(leftovers(dir.path));
  // A folder that is not a synth output is never replaced.
  fs::create_directories(dir.path / "mine");
  std::ofstream(dir.path / "mine/notes.txt") << "keep";
  try {
    generate_dataset(micro_options(), dir.path / "mine", 2);
    FAIL() << "expected a UsageError";
  } catch (const UsageError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir.path / "mine").string() +
                  ": exists, is not empty and holds no manifest.yaml; refusing to replace it");
  }
  EXPECT_EQ(read_text(dir.path / "mine/notes.txt"), "keep");
  EXPECT_FALSE(leftovers(dir.path));
}

int run(const std::string& args, std::string* err) {
  const std::string log =
      (fs::temp_directory_path() / ("wmfc-cli-" + std::to_string(::getpid()) + ".log")).string();
  const int rc =
      std::system((std::string(WMFC_BINARY) + " " + args + " > /dev/null 2> " + log).c_str());
  *err = read_text(log);
  fs::remove(log);
  return WEXITSTATUS(rc);
}

TEST(SynthCli, BadConfigValuesExitWithUsageErrorAndWriteNothing) {
  TempDir dir;
  const std::string config = (fs::path(WMFC_SOURCE_DIR) / "experiments/synth.yaml").string();
  const std::string out = (dir.path / "out").string();
  std::string err;
  EXPECT_EQ(
      run("synth --config " + config + " --out " + out + " --set 'synth.scenarios.failure=[smoke]'",
          &err),
      2);
  EXPECT_NE(
      err.find(
          "synth.scenarios.failure: unknown scenario 'smoke' (out_of_view|occlusion|wide_angle)"),
      std::string::npos)
      << err;
  EXPECT_EQ(run("synth --config " + config + " --out " + out +
                    " --set synth.scales.micro.test.ood=-1 --scale micro",
                &err),
            2);
  EXPECT_NE(err.find("synth.scales.micro.test.ood: must be >= 0, got -1"), std::string::npos)
      << err;
  EXPECT_EQ(run("synth --config " + config + " --out " + out + " --scale big", &err), 2);
  EXPECT_NE(err.find("--scale: unknown scale 'big' (micro|paper|quick)"), std::string::npos) << err;
  EXPECT_EQ(run("synth --config " + config + " --scale micro", &err), 2);
  EXPECT_NE(err.find("synth: --out DIR is required"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(leftovers(dir.path));
}

}  // namespace
}  // namespace wmfc::synth

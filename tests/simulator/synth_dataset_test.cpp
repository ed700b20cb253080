// Whole data sets: counts, determinism, atomic output, and the CLI.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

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

// Every video of the paper-scale site (shipped config, photos included) can be drawn at its
// station and shows its scenario; checked on the ground truth only, so it runs in seconds.
TEST(SynthDataset, EveryPaperSiteVideoCanBeDrawnAtItsStation) {
  SynthOptions o = micro_options("synth.scale=paper");
  const PhotoLibrary photos = load_photo_library(o.photos.folder, o.photos.circles);
  const auto plan = plan_dataset(o, &photos).videos;
  ASSERT_EQ(plan.size(), 257u);
  const RenderOptions r = o.render_for_scale();
  int redraws = 0;
  for (const auto& p : plan) {
    SCOPED_TRACE(p.spec.id + " " + to_string(p.spec.scenario) + " at " + p.station);
    const RenderedVideo v = render_video(p.spec, r, &photos, false);
    EXPECT_TRUE(scenario_holds(v.truth, p.spec.scenario, r.onset, r.frame));
    EXPECT_EQ(v.photo, p.spec.station->photo());  // never falls back to another scene
    EXPECT_EQ(v.scene, p.spec.station->scene_name());
    redraws += v.attempts - 1;
  }
  EXPECT_LT(redraws, 3 * 257);
}

// The unseen-site set at paper scale (every video a new scene, as before sites): every video
// can be drawn, and the photo-backed share is the configured one.
TEST(SynthDataset, EveryPaperNewScenesVideoCanBeDrawn) {
  SynthOptions o = micro_options("synth.scale=paper");
  o.regime = Regime::kNewScenes;
  const PhotoLibrary all = load_photo_library(o.photos.folder, o.photos.circles);
  const DatasetPlan dataset = plan_dataset(o, &all);
  const PhotoLibrary photos = without_photos(all, dataset.site.photo_files());
  const auto& plan = dataset.videos;
  ASSERT_EQ(plan.size(), 257u);
  const RenderOptions r = o.render_for_scale();
  ASSERT_EQ(r.frame, cv::Size(640, 360));
  int photo = 0, asked = 0, redraws = 0;
  int per_class[3] = {}, photo_class[3] = {};
  for (const auto& p : plan) {
    SCOPED_TRACE(p.spec.id + " " + to_string(p.spec.scenario));
    const RenderedVideo v = render_video(p.spec, r, &photos, false);
    EXPECT_TRUE(scenario_holds(v.truth, p.spec.scenario, r.onset, r.frame));
    EXPECT_FALSE(p.spec.station);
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

// The unseen-site regime draws exactly what `wmfc synth` drew before sites existed: the micro
// set's ground truth and video files, hashed (core/artifacts.h) from the output of commit
// 8aed7fb (seed 20240611). The micro site (one procedural station) has no photo station, so no
// photo is withheld from it, and every one of these videos reads as its class once stored.
// The micro new-scenes set's hashes (truth CSV, video) per video, as synth drew them before sites.
const std::map<std::string, std::pair<std::string, std::string>>& micro_new_scenes_hashes() {
  static const std::map<std::string, std::pair<std::string, std::string>> hashes = {
      {"v000", {"95a6a561cea8dc89", "958b91b0c7ccae82"}},
      {"v001", {"1ac11c2928abab75", "21fc6b8e17a406c9"}},
      {"v002", {"42eb6a5f4dff2687", "6af84deb63836279"}},
      {"v003", {"f42e7e7a04d26c1a", "55f6ad0aa42b1238"}},
      {"v004", {"eab179001a8dd9fe", "d14a087befc791a4"}},
      {"v005", {"3fe3ea2e6e04f272", "83a7d999a78bc1c9"}},
      {"v006", {"a77d6c403caa7138", "f676f92c371bbc37"}},
      {"v007", {"d69b8f42026588cd", "f0cb0e25fc38621e"}},
      {"v008", {"79df48f2428a1abd", "d7fb49f074b49184"}},
  };
  return hashes;
}

TEST(SynthDataset, NewScenesRegimeDrawsWhatSynthDrewBeforeSites) {
  TempDir dir;
  SynthOptions o = micro_options("synth.regime=new_scenes");
  const DatasetSummary s = generate_dataset(o, dir.path / "d", 2);
  EXPECT_EQ(s.regime, Regime::kNewScenes);
  EXPECT_EQ(s.photo_backed, 1);
  const auto& before = micro_new_scenes_hashes();
  const Manifest m = load_manifest(dir.path / "d/manifest.yaml");
  EXPECT_EQ(m.regime, Regime::kNewScenes);
  ASSERT_EQ(m.videos.size(), before.size());
  for (const auto& e : m.videos) {
    SCOPED_TRACE(e.id);
    EXPECT_EQ(hash_file(dir.path / "d/truth" / (e.id + ".csv")), before.at(e.id).first);
    EXPECT_EQ(hash_file(e.path), before.at(e.id).second);
    EXPECT_EQ(e.site, "new-scenes-20240611");
    EXPECT_EQ(e.station, e.id);
  }
  EXPECT_EQ(read_text(dir.path / "d/scenes.csv"),
            "id,station,scenario,scene,photo,draws,label_redraws,final_read_share\n"
            "v000,v000,success,procedural:tiles,0,1,0,1.00\n"
            "v001,v001,out_of_view,procedural:block wall,0,1,0,0.00\n"
            "v002,v002,success,IMG_0757.jpg,1,2,0,1.00\n"
            "v003,v003,occlusion,procedural:tiles,0,21,6,0.17\n"
            "v004,v004,success,procedural:metal cladding,0,1,0,1.00\n"
            "v005,v005,wide_angle,procedural:boards,0,1,0,0.00\n"
            "v006,v006,success,procedural:boards,0,1,0,0.80\n"
            "v007,v007,out_of_view,procedural:boards,0,1,0,0.00\n"
            "v008,v008,shadow,procedural:metal cladding,0,1,0,0.00\n");
}

// Only the test split (synth --splits test): the same test videos as in the whole set, no others.
TEST(SynthDataset, OneSplitDrawsTheSameVideosAsTheWholeSet) {
  TempDir dir;
  SynthOptions o = micro_options("synth.regime=new_scenes");
  o.splits = {Split::kTest};
  const DatasetSummary s = generate_dataset(o, dir.path / "t", 2);
  const Manifest m = load_manifest(dir.path / "t/manifest.yaml");
  EXPECT_EQ(s.videos, 3);
  ASSERT_EQ(m.videos.size(), 3u);
  EXPECT_EQ(m.select(Split::kTest).size(), 3u);
  for (const auto& e : m.videos) {
    SCOPED_TRACE(e.id);
    EXPECT_EQ(hash_file(dir.path / "t/truth" / (e.id + ".csv")),
              micro_new_scenes_hashes().at(e.id).first);
    EXPECT_EQ(hash_file(e.path), micro_new_scenes_hashes().at(e.id).second);
  }
}

// The micro site: one station, in every split; the manifest says so and passes its own check.
TEST(SynthDataset, SiteManifestNamesTheSiteAndStations) {
  TempDir dir;
  const DatasetSummary s = generate_dataset(micro_options(), dir.path / "d", 2);
  EXPECT_EQ(s.regime, Regime::kSite);
  EXPECT_EQ(s.site, "site-20240611");
  EXPECT_EQ(s.stations, 1);
  const Manifest m = load_manifest(dir.path / "d/manifest.yaml");
  EXPECT_EQ(m.regime, Regime::kSite);
  for (const auto& e : m.videos) {
    EXPECT_EQ(e.site, "site-20240611");
    EXPECT_EQ(e.station, "st01");
  }
  EXPECT_EQ(m.stations_table(),
            "site site-20240611: 1 station\n"
            "station  train    val  calib   test  total\n"
            "st01         2      2      2      3      9\n");
  // Same site, another video seed: the same station, other videos.
  SynthOptions again = micro_options();
  again.video_seed = 3;
  generate_dataset(again, dir.path / "e", 2);
  const Manifest m2 = load_manifest(dir.path / "e/manifest.yaml");
  EXPECT_EQ(m2.videos.front().station, "st01");
  EXPECT_NE(hash_file(dir.path / "d/videos/v000.mp4"), hash_file(dir.path / "e/videos/v000.mp4"));
  const std::string scenes = read_text(dir.path / "e/scenes.csv");
  const std::string first_scene = read_text(dir.path / "d/scenes.csv");
  // The station's scene (column 4) is the same in both.
  auto scene_of = [](const std::string& csv) {
    const std::string row = csv.substr(csv.find('\n') + 1);
    std::vector<std::string> fields;
    std::size_t start = 0;
    for (int k = 0; k < 4; ++k) {
      const std::size_t comma = row.find(',', start);
      fields.push_back(row.substr(start, comma - start));
      start = comma + 1;
    }
    return fields[3];
  };
  EXPECT_EQ(scene_of(scenes), scene_of(first_scene));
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
  EXPECT_EQ(run("synth --config " + config + " --out " + out + " --regime unseen", &err), 2);
  EXPECT_NE(err.find("--regime: unknown regime 'unseen' (site|new_scenes)"), std::string::npos)
      << err;
  EXPECT_EQ(
      run("synth --config " + config + " --out " + out + " --set synth.regime=unseen --scale micro",
          &err),
      2);
  EXPECT_NE(err.find("synth.regime: must be one of site|new_scenes, got 'unseen'"),
            std::string::npos)
      << err;
  EXPECT_EQ(
      run("synth --config " + config + " --out " + out + " --scale micro --splits test,dev", &err),
      2);
  EXPECT_NE(err.find("--splits: unknown split 'dev' (train|val|calib|test)"), std::string::npos)
      << err;
  EXPECT_EQ(
      run("synth --config " + config + " --out " + out + " --scale micro --splits test", &err), 2);
  EXPECT_NE(err.find("--splits: a site's data set needs its train split (every station of the "
                     "other splits is trained on); the unseen-site set (--regime new_scenes) may "
                     "hold the test split alone"),
            std::string::npos)
      << err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(leftovers(dir.path));
}

}  // namespace
}  // namespace wmfc::synth

#include "core/manifest.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/video.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

// A manifest folder with two 10-frame videos (1 s at 10 fps).
struct Fixture {
  TempDir dir;
  Fixture() {
    std::vector<cv::Mat> frames(10, cv::Mat(32, 48, CV_8UC3, cv::Scalar(90, 120, 150)));
    wmfc::write_video(dir.path / "videos" / "a.mp4", frames, 10);
    wmfc::write_video(dir.path / "videos" / "b.mp4", frames, 10);
  }
  fs::path manifest(const std::string& entries) const {
    return dir.write("manifest.yaml", "format_version: 1\nvideos:\n" + entries);
  }
};

const std::string kGood =
    "  - {id: a, path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 0.5}\n"
    "  - {id: b, path: videos/b.mp4, class: ood, split: test, fps: 10, onset_s: 0.2, scenario: "
    "glare, severity: 0.4}\n";

}  // namespace

TEST(Manifest, LoadsValidManifestAndCounts) {
  Fixture f;
  const auto m = wmfc::load_manifest(f.manifest(kGood), true);
  ASSERT_EQ(m.videos.size(), 2u);
  EXPECT_EQ(m.videos[1].scenario, "glare");
  EXPECT_DOUBLE_EQ(m.videos[1].severity, 0.4);
  EXPECT_EQ(m.videos[0].path, f.dir.path / "videos" / "a.mp4");
  EXPECT_EQ(m.select(wmfc::Split::kTest, wmfc::VideoClass::kOod).size(), 1u);
  EXPECT_EQ(m.select(wmfc::Split::kCalib).size(), 0u);
  EXPECT_NE(m.counts_table().find("train         1        0        0        1"), std::string::npos)
      << m.counts_table();
}

TEST(Manifest, SaveLoadRoundTrip) {
  Fixture f;
  auto m = wmfc::load_manifest(f.manifest(kGood));
  wmfc::save_manifest(m, f.dir.path / "copy.yaml");
  auto back = wmfc::load_manifest(f.dir.path / "copy.yaml");
  ASSERT_EQ(back.videos.size(), m.videos.size());
  for (std::size_t i = 0; i < m.videos.size(); ++i) {
    EXPECT_EQ(back.videos[i].id, m.videos[i].id);
    EXPECT_EQ(back.videos[i].path, m.videos[i].path);
    EXPECT_EQ(back.videos[i].video_class, m.videos[i].video_class);
    EXPECT_EQ(back.videos[i].split, m.videos[i].split);
    EXPECT_DOUBLE_EQ(back.videos[i].onset_s, m.videos[i].onset_s);
    EXPECT_DOUBLE_EQ(back.videos[i].severity, m.videos[i].severity);
  }
}

// `topic`: a ROS bag's image topic (core/ros_bag.h), optional, kept through a save.
TEST(Manifest, TopicRoundTrip) {
  Fixture f;
  const auto m = wmfc::load_manifest(f.manifest(
      "  - {id: a, path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 0.5, "
      "topic: /camera/image_raw}\n"
      "  - {id: b, path: videos/b.mp4, class: ood, split: test, fps: 10, onset_s: 0.2}\n"));
  EXPECT_EQ(m.videos[0].topic, "/camera/image_raw");
  EXPECT_EQ(m.videos[1].topic, "");
  wmfc::save_manifest(m, f.dir.path / "copy.yaml");
  const auto back = wmfc::load_manifest(f.dir.path / "copy.yaml");
  EXPECT_EQ(back.videos[0].topic, "/camera/image_raw");
  EXPECT_EQ(back.videos[1].topic, "");
  const std::string text = wmfc::read_text(f.dir.path / "copy.yaml");
  EXPECT_NE(text.find("topic: /camera/image_raw"), std::string::npos) << text;
  EXPECT_EQ(text.find("topic"), text.rfind("topic")) << text;  // only the entry that has one
}

TEST(Manifest, ValidationFailuresNameTheEntry) {
  Fixture f;
  const std::string file = (f.dir.path / "manifest.yaml").string();
  EXPECT_EQ(
      error_of([&] {
        wmfc::load_manifest(f.manifest(
            "  - {id: a, path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 0}\n"
            "  - {id: a, path: videos/b.mp4, class: success, split: train, fps: 10, onset_s: "
            "0}\n"));
      }),
      file + ":4: videos[1]: duplicate id 'a'");
  EXPECT_EQ(
      error_of([&] {
        wmfc::load_manifest(f.manifest(
            "  - {id: a, path: videos/a.mp4, class: win, split: train, fps: 10, onset_s: 0}\n"));
      }),
      file + ":3: videos[0] (a): unknown class 'win' (success|failure|ood)");
  EXPECT_EQ(
      error_of([&] {
        wmfc::load_manifest(f.manifest(
            "  - {id: a, path: videos/a.mp4, class: ood, split: dev, fps: 10, onset_s: 0}\n"));
      }),
      file + ":3: videos[0] (a): unknown split 'dev' (train|val|calib|test)");
  EXPECT_EQ(
      error_of([&] {
        wmfc::load_manifest(f.manifest(
            "  - {id: a, path: videos/zz.mp4, class: ood, split: test, fps: 10, onset_s: 0}\n"));
      }),
      file + ":3: videos[0] (a): video not found: " + (f.dir.path / "videos/zz.mp4").string());
  EXPECT_EQ(
      error_of([&] {
        wmfc::load_manifest(f.manifest("  - {id: a, path: videos/a.mp4, class: ood, split: test, "
                                       "fps: 10, onset_s: 3.5}\n"),
                            true);
      }),
      file + ":3: videos[0] (a): onset_s 3.500000 is after the end of the video (1.000000 s)");
  EXPECT_EQ(error_of([&] {
              wmfc::load_manifest(f.manifest(
                  "  - {id: a, path: videos/a.mp4, class: ood, split: test, onset_s: 0}\n"));
            }),
            file + ":3: videos[0]: missing `fps`");
  EXPECT_EQ(error_of([&] {
              wmfc::load_manifest(f.manifest(
                  "  - {id: a, path: videos/a.mp4, class: ood, split: test, fps: 10, onset: 0}\n"));
            }),
            file + ":3: videos[0].onset: unknown key");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(f.manifest("")); }),
            file + ":1: manifest has no `videos:` list");
}

// Found by fuzz_manifest (fuzz/regressions/fuzz_manifest): a list or map where text belongs
// escaped as yaml-cpp's untyped BadConversion.
TEST(Manifest, ListOrMapWhereTextBelongsNamesTheKey) {
  Fixture f;
  const auto file = f.manifest(
      "  - {id: [a], path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 0}\n");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(file); }),
            file.string() + ":3: videos[0].id: must be text");
  const auto keyed = f.manifest(
      "  - {? [x]: 1, id: a, path: videos/a.mp4, class: success, split: train, fps: 10}\n");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(keyed); }),
            keyed.string() + ":3: videos[0]: keys must be names");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(f.dir.path); }),
            f.dir.path.string() + ": manifest is not a file");
}

// Found by fuzz_manifest (fuzz/regressions/fuzz_manifest/id_not_utf8_round_trip): an id with
// bytes that are not UTF-8 loaded, but save_manifest wrote another id.
TEST(Manifest, TextThatIsNotPrintableUtf8NamesTheKey) {
  Fixture f;
  const auto bad = f.manifest(
      "  - {id: a\xA4, path: videos/a.mp4, class: success, split: train, fps: 10, "
      "onset_s: 0}\n");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(bad); }),
            bad.string() + ":3: videos[0].id: must be UTF-8 text without control characters");
  const auto control = f.manifest(
      "  - {id: a, path: \"videos/a.mp4\\n\", class: success, split: train, fps: 10, "
      "onset_s: 0}\n");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(control); }),
            control.string() + ":3: videos[0].path: must be UTF-8 text without control characters");
  // Text outside ASCII is fine and survives the round trip.
  const auto utf8 = f.manifest(
      "  - {id: \"jauge-\u00e9\u6e2c\", path: videos/a.mp4, class: success, split: train, "
      "fps: 10, onset_s: 0}\n");
  const auto m = wmfc::load_manifest(utf8);
  wmfc::save_manifest(m, f.dir.path / "again.yaml");
  EXPECT_EQ(wmfc::load_manifest(f.dir.path / "again.yaml").videos.at(0).id,
            "jauge-\xC3\xA9\xE6\xB8\xAC");
}

TEST(Manifest, NewerFormatIsRefused) {
  Fixture f;
  const auto file = f.dir.write("manifest.yaml", "format_version: 9\nvideos: []\n");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(file); }),
            file.string() + ": manifest format version 9 is newer than this wmfc reads (1)");
}

TEST(Manifest, MissingFile) {
  EXPECT_EQ(error_of([] { wmfc::load_manifest("/nope/manifest.yaml"); }),
            "/nope/manifest.yaml: manifest not found");
}

// A data set is its folder: a path that leaves it (.., absolute) is refused with the line and
// the path; one that only passes through .. inside the folder is fine.
TEST(Manifest, PathsThatLeaveTheManifestsFolderAreRefused) {
  Fixture f;
  const std::string file = (f.dir.path / "manifest.yaml").string();
  for (const std::string path : {"../outside/a.mp4", "videos/../../x.mp4", "/etc/hostname", ".."}) {
    EXPECT_EQ(error_of([&] {
                wmfc::load_manifest(f.manifest("  - {id: a, path: \"" + path +
                                               "\", class: ood, split: test, fps: 10, "
                                               "onset_s: 0}\n"));
              }),
              file + ":3: videos[0] (a): path '" + path +
                  "' leads outside the manifest's folder (a path is relative to it)")
        << path;
  }
  const auto m = wmfc::load_manifest(f.manifest(
      "  - {id: a, path: videos/../videos/a.mp4, class: ood, split: test, fps: 10, onset_s: 0}\n"));
  EXPECT_EQ(m.videos.at(0).path, f.dir.path / "videos" / "a.mp4");
}

namespace {

// Four videos at two stations of one site: st01 in train and test, st02 in train and calib.
std::string site_entries(const std::string& calib_station = "st02") {
  return "  - {id: a, path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 0, "
         "site: site-7, station: st01}\n"
         "  - {id: b, path: videos/b.mp4, class: failure, split: train, fps: 10, onset_s: 0, "
         "site: site-7, station: st02}\n"
         "  - {id: c, path: videos/a.mp4, class: success, split: calib, fps: 10, onset_s: 0, "
         "site: site-7, station: " +
         calib_station +
         "}\n"
         "  - {id: d, path: videos/b.mp4, class: ood, split: test, fps: 10, onset_s: 0, "
         "site: site-7, station: st01}\n";
}

}  // namespace

// `site`, `station` and the top-level `regime` are optional, survive a save and a reload, and a
// manifest without them (every one written before sites) loads as before.
TEST(Manifest, SiteStationAndRegimeRoundTrip) {
  Fixture f;
  const auto old = wmfc::load_manifest(f.manifest(kGood));
  EXPECT_EQ(old.regime, wmfc::Regime::kUndeclared);
  EXPECT_EQ(old.videos[0].site, "");
  EXPECT_EQ(old.videos[0].station, "");
  EXPECT_EQ(old.stations_table(), "no video names its station\n");

  const auto file =
      f.dir.write("manifest.yaml", "format_version: 1\nregime: site\nvideos:\n" + site_entries());
  const auto m = wmfc::load_manifest(file);
  EXPECT_EQ(m.regime, wmfc::Regime::kSite);
  EXPECT_EQ(m.videos[2].site, "site-7");
  EXPECT_EQ(m.videos[2].station, "st02");
  wmfc::save_manifest(m, f.dir.path / "copy.yaml");
  const auto back = wmfc::load_manifest(f.dir.path / "copy.yaml");
  EXPECT_EQ(back.regime, wmfc::Regime::kSite);
  ASSERT_EQ(back.videos.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.videos[i].site, m.videos[i].site);
    EXPECT_EQ(back.videos[i].station, m.videos[i].station);
  }
  EXPECT_EQ(m.stations_table(),
            "site site-7: 2 stations\n"
            "station  train    val  calib   test  total\n"
            "st01         1      0      0      1      2\n"
            "st02         1      0      1      0      2\n");
  wmfc::save_manifest(old, f.dir.path / "old.yaml");
  EXPECT_EQ(wmfc::read_text(f.dir.path / "old.yaml").find("regime"), std::string::npos);
}

TEST(Manifest, SiteAndStationComeTogetherAndTheRegimeIsKnown) {
  Fixture f;
  const std::string file = (f.dir.path / "manifest.yaml").string();
  EXPECT_EQ(error_of([&] {
              wmfc::load_manifest(
                  f.manifest("  - {id: a, path: videos/a.mp4, class: success, "
                             "split: train, fps: 10, onset_s: 0, station: st01}\n"));
            }),
            file + ":3: videos[0] (a): `site` and `station` come together (station without site)");
  EXPECT_EQ(error_of([&] {
              wmfc::load_manifest(
                  f.manifest("  - {id: a, path: videos/a.mp4, class: success, "
                             "split: train, fps: 10, onset_s: 0, site: [x], "
                             "station: st01}\n"));
            }),
            file + ":3: videos[0].site: must be text");
  EXPECT_EQ(error_of([&] {
              f.dir.write("manifest.yaml",
                          "format_version: 1\nregime: unseen\nvideos:\n" + site_entries());
              wmfc::load_manifest(file);
            }),
            file + ":2: regime: unknown regime 'unseen' (site|new_scenes)");
}

// A declared regime is checked against the splits: the error names the file, the station and a
// video that contradicts it.
TEST(Manifest, ARegimeTheSplitsContradictIsRefused) {
  Fixture f;
  const std::string file = (f.dir.path / "manifest.yaml").string();
  auto load = [&](const std::string& regime, const std::string& entries) {
    f.dir.write("manifest.yaml", "format_version: 1\nregime: " + regime + "\nvideos:\n" + entries);
    return error_of([&] { wmfc::load_manifest(file); });
  };
  EXPECT_EQ(load("site", site_entries()), "(no error)");
  // The calibration video's station st03 has no train video.
  EXPECT_EQ(load("site", site_entries("st03")),
            file +
                ": regime site: station st03 (site site-7) has calib videos (c) but none in "
                "train; every station of a site is seen in training");
  EXPECT_EQ(
      load("site", site_entries() + "  - {id: e, path: videos/a.mp4, class: success, split: train, "
                                    "fps: 10, onset_s: 0, site: site-8, station: st01}\n"),
      file +
          ": regime site: video e is at site site-8, the others before it at site-7 (a "
          "site data set is one site)");
  EXPECT_EQ(load("site", kGood),
            file +
                ": regime site: video a names no site and station (every video of a "
                "declared regime does)");
  // The same videos are no unseen-site set: st01 is in train and test.
  EXPECT_EQ(load("new_scenes", site_entries()),
            file +
                ": regime new_scenes: station st01 (site site-7) has videos in train (a) and "
                "test (d); a new scene is seen in one split only");
  const std::string unseen =
      "  - {id: a, path: videos/a.mp4, class: success, split: train, fps: 10, onset_s: 0, "
      "site: n, station: a}\n"
      "  - {id: b, path: videos/b.mp4, class: ood, split: test, fps: 10, onset_s: 0, "
      "site: n, station: b}\n";
  EXPECT_EQ(load("new_scenes", unseen), "(no error)");
  EXPECT_EQ(wmfc::load_manifest(file).stations_table(), "site n: 2 stations, one video each\n");
  // Without a regime nothing is checked.
  f.manifest(site_entries("st03"));
  EXPECT_EQ(wmfc::load_manifest(file).videos.size(), 4u);
}

// Bad media and data through the binary (docs/reliability.md, section 5): each case ends with
// exit code 3 and one line on stderr naming the file and the problem, and what was written
// before stays. The messages are asserted whole.
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "core/video.h"
#include "tests/cli/spawn.h"
#include "tests/pipeline/live_fixture.h"

namespace fs = std::filesystem;
using wmfc::test::fixture_frames;
using wmfc::test::LiveFixture;
using wmfc::test::read_file;
using wmfc::test::shell_output;

namespace {

struct Outcome {
  int code = -1;
  std::string out, err;
};

class BadInputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fixture_ = new LiveFixture();
    const fs::path v = fixture_->dir / "videos";
    fs::create_directories(v);
    wmfc::write_video(v / "good.mp4", fixture_frames(6), 10.0);
    wmfc::write_video(v / "cut.mp4", fixture_frames(20), 10.0);
    fs::resize_file(v / "cut.mp4", fs::file_size(v / "cut.mp4") / 2);  // its index is gone
    wmfc::write_video(v / "cut.avi", fixture_frames(20), 10.0);
    fs::resize_file(v / "cut.avi", fs::file_size(v / "cut.avi") / 2);  // index up front
    std::ofstream(v / "empty.mp4").close();
    std::ofstream(v / "notes.mp4") << "this is not a video\n";
    wmfc::write_video(v / "one.mp4", fixture_frames(1), 10.0);
    wmfc::write_video(v / "stray", fixture_frames(4), 10.0);
    std::ofstream(v / "stray" / "notes.txt") << "not a frame\n";
    wmfc::write_video(v / "broken", fixture_frames(4), 10.0);
    std::ofstream(v / "broken" / "000002.png") << "not a png\n";
    // As a new user met it (docs/reliability.md §5): the third JPEG of a frame folder cut at 500
    // bytes, and frames of 1x1 pixels.
    fs::create_directories(v / "torn");
    const auto frames = fixture_frames(4);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      std::vector<uchar> jpeg;
      cv::imencode(".jpg", frames[i], jpeg);
      std::ofstream(v / "torn" / ("00000" + std::to_string(i) + ".jpg"), std::ios::binary)
          .write(reinterpret_cast<const char*>(jpeg.data()), i == 2 ? 500 : jpeg.size());
    }
    fs::copy_file(v / "torn" / "000002.jpg", v / "torn.jpg");
    fs::create_directories(v / "tiny");
    for (const char* name : {"000000.png", "000001.png"})
      cv::imwrite((v / "tiny" / name).string(), cv::Mat(1, 1, CV_8UC3, cv::Scalar(90, 90, 90)));
    bands_ = new fs::path(fixture_->write_bands("bands.json", 1e9, 1e9));
  }
  static void TearDownTestSuite() {
    delete bands_;
    delete fixture_;
  }

  static Outcome wmfc_run(const std::string& arguments) {
    const fs::path err = fixture_->dir / "run.err";
    Outcome r;
    r.out = shell_output(
        std::string(WMFC_BINARY) + " --quiet --threads 1 " + arguments + " 2>" + err.string(),
        &r.code);
    r.err = read_file(err);
    return r;
  }
  // A manifest beside the videos listing `paths` (class success, split train), each with its
  // file name as id: one video, one cache entry, whichever manifest lists it.
  static fs::path manifest(const std::string& name, const std::vector<std::string>& paths) {
    std::string yaml = "format_version: 1\nvideos:\n";
    for (std::size_t i = 0; i < paths.size(); ++i) {
      yaml += "  - {id: " + fs::path(paths[i]).filename().string() + ", path: \"" + paths[i] +
              "\", class: success, split: train, fps: 10, onset_s: 0}\n";
    }
    return fixture_->tmp.write(name, yaml);
  }
  static Outcome encode(const fs::path& manifest_file) {
    return wmfc_run("encode -c " + fixture_->config.string() +
                    " --set data.manifest=" + manifest_file.string());
  }
  static Outcome monitor(const std::string& source) {
    return wmfc_run("monitor --bands " + bands_->string() + " --source " + source + " --fps 10");
  }
  static std::string video(const std::string& name) {
    return (fixture_->dir / "videos" / name).string();
  }
  static void expect_one_line(const Outcome& r, const std::string& message) {
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_EQ(r.err, "wmfc: error: " + message + "\n");
  }

  static LiveFixture* fixture_;
  static fs::path* bands_;
};

LiveFixture* BadInputs::fixture_ = nullptr;
fs::path* BadInputs::bands_ = nullptr;

TEST_F(BadInputs, VideoFilesThatAreNotWholeVideos) {
  const std::string unopenable =
      ": cannot open video (not a video file, or one cut off before its index)";
  expect_one_line(encode(manifest("cut_mp4.yaml", {"videos/cut.mp4"})),
                  video("cut.mp4") + unopenable);
  expect_one_line(encode(manifest("notes.yaml", {"videos/notes.mp4"})),
                  video("notes.mp4") + unopenable);
  expect_one_line(encode(manifest("empty.yaml", {"videos/empty.mp4"})),
                  video("empty.mp4") + ": empty file (0 bytes), not a video");
  expect_one_line(
      wmfc_run("manifest check " + manifest("empty2.yaml", {"videos/empty.mp4"}).string()),
      video("empty.mp4") + ": empty file (0 bytes), not a video");
  const Outcome avi = encode(manifest("cut_avi.yaml", {"videos/cut.avi"}));
  EXPECT_EQ(avi.code, 3);
  const std::string prefix =
      "wmfc: error: " + video("cut.avi") + ": truncated or corrupt: decoding stopped at frame ";
  EXPECT_EQ(avi.err.rfind(prefix, 0), 0u) << avi.err;
  EXPECT_EQ(avi.err.substr(avi.err.size() - 7), " of 20\n") << avi.err;
  EXPECT_EQ(std::count(avi.err.begin(), avi.err.end(), '\n'), 1) << avi.err;

  // monitor: the same problems, the same one line (a cut video is not an inspection's end).
  const Outcome live_avi = monitor(video("cut.avi"));
  EXPECT_EQ(live_avi.code, 3);
  EXPECT_EQ(live_avi.err, avi.err);
  expect_one_line(monitor(video("empty.mp4")),
                  video("empty.mp4") + ": empty file (0 bytes), not a video");
  expect_one_line(monitor(video("notes.mp4")),
                  video("notes.mp4") +
                      ": cannot open as a video, camera or stream (OpenCV back ends: FFmpeg for "
                      "files and URLs, V4L2 for /dev/video*)");
}

TEST_F(BadInputs, OneFrameVideoEncodesButCannotBeDecided) {
  EXPECT_EQ(encode(manifest("one.yaml", {"videos/one.mp4"})).code, 0);
  const Outcome r = monitor(video("one.mp4"));
  EXPECT_EQ(r.code, 3);
  const std::string expected = "wmfc: error: " + video("one.mp4") +
                               ": the stream ended after 1 frames; a decision needs two kept "
                               "frames (data.skip = 1)\n";
  ASSERT_GE(r.err.size(), expected.size());
  EXPECT_EQ(r.err.substr(r.err.size() - expected.size()), expected) << r.err;
}

// calibrate (and eval, through the same loader) name a video too short to be scored.
TEST_F(BadInputs, OneFrameVideoInTheCalibrationSplitIsNamed) {
  const fs::path m = fixture_->tmp.write(
      "calib_one.yaml",
      "format_version: 1\nvideos:\n"
      "  - {id: s, path: videos/good.mp4, class: success, split: train, fps: 10, onset_s: 0}\n"
      "  - {id: f, path: videos/good.mp4, class: failure, split: train, fps: 10, onset_s: 0}\n"
      "  - {id: one, path: videos/one.mp4, class: success, split: calib, fps: 10, onset_s: 0}\n"
      "  - {id: g, path: videos/good.mp4, class: failure, split: calib, fps: 10, onset_s: 0}\n");
  const Outcome r = wmfc_run(
      "calibrate -c " + fixture_->config.string() + " --set data.manifest=" + m.string() +
      " --set calibration.bands=" + (fixture_->dir / "calibrated" / "bands.json").string());
  EXPECT_EQ(r.code, 3) << r.err;
  const std::string expected = "wmfc: error: " + video("one.mp4") +
                               " (one): 1 kept frame; a trajectory needs two or more to be "
                               "scored (data.skip = 1)\n";
  ASSERT_GE(r.err.size(), expected.size()) << r.err;
  EXPECT_EQ(r.err.substr(r.err.size() - expected.size()), expected) << r.err;
  EXPECT_FALSE(fs::exists(fixture_->dir / "calibrated" / "bands.json"));
}

// Only .png/.jpg/.jpeg files are frames: a stray text file is not read; a .png that is not an
// image is named with its index.
TEST_F(BadInputs, FrameFolders) {
  EXPECT_EQ(encode(manifest("stray.yaml", {"videos/stray"})).code, 0);
  expect_one_line(encode(manifest("broken.yaml", {"videos/broken"})),
                  video("broken") + "/000002.png: frame 2: not a JPEG or PNG image");
}

// A torn JPEG is refused by every reader and never scored: monitor stops at it (exit 3) with the
// lines of the pairs before it, encode and read name it; a 1x1 frame is named by its size.
TEST_F(BadInputs, TornAndTinyFramesAreRefusedAndNeverScored) {
  const std::string torn = video("torn") + "/000002.jpg: frame 2: torn JPEG: the data ends " +
                           "inside a segment, before its image data (500 bytes; the file was "
                           "cut off)";
  const Outcome live = monitor(video("torn"));
  expect_one_line(live, torn);
  const auto lines = wmfc::test::json_lines(live.out);
  ASSERT_EQ(lines.size(), 1u) << live.out;  // pair 0 (frames 0, 1); no final decision
  EXPECT_EQ(lines[0].at("pair"), 0) << live.out;
  expect_one_line(encode(manifest("torn.yaml", {"videos/torn"})), torn);
  expect_one_line(wmfc_run("read " + video("torn.jpg")),
                  video("torn.jpg") + ": torn JPEG: the data ends inside a segment, before its "
                                      "image data (500 bytes; the file was cut off)");
  const Outcome tiny = monitor(video("tiny"));
  expect_one_line(tiny, video("tiny") + "/000000.png: frame 0 is 1x1: a frame smaller than "
                                        "16x16 pixels cannot show a gauge's dial");
  EXPECT_EQ(tiny.out, "");
}

TEST_F(BadInputs, ManifestPathThatLeavesItsFolder) {
  const fs::path m = manifest("escape.yaml", {"../outside.mp4"});
  expect_one_line(
      wmfc_run("manifest check " + m.string()),
      m.string() +
          ":3: videos[0] (outside.mp4): path '../outside.mp4' leads outside the manifest's "
          "folder (a path is relative to it)");
}

// A bad video after a good one: the good one's cache entry, written first, stays and is a hit.
TEST_F(BadInputs, WhatWasWrittenBeforeTheBadVideoStays) {
  const Outcome failed = encode(manifest("mixed.yaml", {"videos/good.mp4", "videos/notes.mp4"}));
  EXPECT_EQ(failed.code, 3) << failed.err;
  const Outcome again = encode(manifest("good.yaml", {"videos/good.mp4"}));
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("encoded 0 frames"), std::string::npos) << again.out;
}

// A bands file edited by hand (more cases, each message whole: tests/calibration/bands_test.cpp).
TEST_F(BadInputs, HandEditedBands) {
  nlohmann::json doc = nlohmann::json::parse(read_file(*bands_));
  doc["models"]["success"]["metrics"][wmfc::test::kMetric]["thresholds"][0]["empirical"]["eta"] = 7;
  const fs::path edited = fixture_->tmp.write("edited.json", doc.dump());
  expect_one_line(
      wmfc_run("monitor --bands " + edited.string() + " --source " + video("good.mp4")),
      edited.string() +
          ": models.success.metrics.latent_pred_error.thresholds: empirical threshold at q=0.9 "
          "is not the order statistic s_(k) of the stored scores");
}

}  // namespace

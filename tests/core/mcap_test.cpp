// ROS 2 bags in MCAP as video input (core/mcap.h), on files written by the official @mcap/core
// writer with @foxglove/cdr's serialiser (tests/core/mcap_writer/write_mcap.mjs, run by node),
// never by wmfc: every pixel and time stamp against the writer's formula, for zstd, lz4 and
// uncompressed chunks and for a file without chunks; each encoding, big-endian CDR, read_video
// and the live frame source on it; and the exact error of a missing topic, an unknown encoding,
// a message that is not an image, a truncated file and a damaged one.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "core/manifest.h"
#include "core/mcap.h"
#include "core/video.h"
#include "pipeline/frame_source.h"
#include "tests/core/recording_test_util.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::error_of;
using wmfc::test::expect_read_video_and_live_source;
using wmfc::test::expect_recorded_frames;
using wmfc::test::expect_red_channel;
using wmfc::test::expect_same_frames;
using wmfc::test::expect_topic_errors;
using wmfc::test::recorded_frame;
using wmfc::test::TempDir;

namespace {

constexpr int kFrames = wmfc::test::kRecordedFrames;

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// Writes `out` with write_mcap.mjs; `options` are its command-line options.
void write_mcap(const fs::path& out, const std::string& options) {
  const std::string writer = std::string(WMFC_SOURCE_DIR) + "/tests/core/mcap_writer";
  ASSERT_TRUE(fs::exists(writer + "/node_modules/@mcap/core"))
      << "the MCAP writer's npm packages are missing (scripts/install_deps.sh installs them)";
  const std::string command = "node " + writer + "/write_mcap.mjs " + out.string() + " " + options;
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
}

// One file per way of storing messages; the expected frames as PNG files for the compressed
// topic.
class Mcap : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    const fs::path png = dir.path / "png";
    fs::create_directories(png);
    for (int i = 0; i < kFrames; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%03d.png", i);
      ASSERT_TRUE(cv::imwrite((png / name).string(), recorded_frame(i)));
    }
    file = dir.path / "inspection.mcap";
    write_mcap(file, std::string("--frames ") + std::to_string(kFrames) + " --png-dir " +
                         png.string() + " --chunk-size 20000 " + GetParam());
  }
  TempDir dir;
  fs::path file;
};

INSTANTIATE_TEST_SUITE_P(Storage, Mcap,
                         ::testing::Values("--compression zstd", "--compression lz4",
                                           "--compression none", "--unchunked"));

TEST_P(Mcap, RawFramesInLogTimeOrderWithTheirHeaderStamps) {
  // The header's stamps, not the log times.
  const wmfc::RecordedFrames rgb = wmfc::read_mcap(file, "/camera/image_raw");
  expect_recorded_frames(rgb);
  // Big-endian CDR, bgra8 and lossless png give the same frames; mono8 the red channel.
  expect_same_frames(wmfc::read_mcap(file, "/camera/image_be"), rgb);
  expect_same_frames(wmfc::read_mcap(file, "/camera/image_bgra"), rgb);
  expect_same_frames(wmfc::read_mcap(file, "/camera/image/compressed"), rgb);
  const wmfc::RecordedFrames mono = wmfc::read_mcap(file, "/camera/image_mono");
  expect_red_channel(mono, rgb);
}

TEST_P(Mcap, ReadVideoAndTheLiveSourceReadTheTopic) {
  expect_read_video_and_live_source(file, "/camera/image/compressed", "/camera/image_raw");
}

// A manifest entry on a recording may leave fps out: its topic's stamps give it (10 fps), and
// probing checks the onset against the duration they give (5 frames at 10 fps: 0.5 s).
TEST_P(Mcap, AManifestEntryTakesItsFpsFromTheStamps) {
  const fs::path manifest = dir.path / "manifest.yaml";
  const auto write = [&](const std::string& onset) {
    std::ofstream(manifest) << "format_version: 1\nvideos:\n"
                               "  - {id: a, path: inspection.mcap, topic: /camera/image_raw, "
                               "class: success, split: train, onset_s: "
                            << onset << "}\n";
  };
  write("0.3");
  const wmfc::Manifest m = wmfc::load_manifest(manifest, true);
  EXPECT_EQ(m.videos[0].fps, 10.0);
  write("0.9");
  EXPECT_EQ(error_of([&] { wmfc::load_manifest(manifest, true); }),
            manifest.string() + ":3: videos[0] (a): onset_s 0.900000 is after the end of the " +
                "video (0.500000 s)");
  const wmfc::VideoInfo info = wmfc::probe_video(file, "/camera/image/compressed");
  EXPECT_EQ(info.frames, kFrames);
  EXPECT_EQ(info.fps, 10.0);
}

TEST_P(Mcap, BadTopicsEncodingsAndFilesAreClearErrors) {
  const std::string topics =
      "/camera/image_raw, /camera/image_be, /camera/image_bgra, /camera/image_mono, "
      "/camera/image/compressed, /camera/image_yuv";
  expect_topic_errors([&](const std::string& topic) { wmfc::read_mcap(file, topic); },
                      file.string(), topics, "msg/");
  EXPECT_EQ(error_of([&] { wmfc::read_mcap(dir.path / "none.mcap", "/camera/image_raw"); }),
            (dir.path / "none.mcap").string() + ": MCAP file not found");

  // Cut anywhere before its closing magic: refused, never read as a shorter video.
  const std::string bytes = file_bytes(file);
  for (const std::size_t size : {bytes.size() / 2, bytes.size() - 1, std::size_t{20}}) {
    const std::string error =
        error_of([&] { wmfc::parse_mcap(bytes.substr(0, size), "cut.mcap", "/camera/image_raw"); });
    EXPECT_EQ(error.rfind("cut.mcap: truncated MCAP file: ", 0), 0u) << size << ": " << error;
  }
  EXPECT_EQ(error_of([&] { wmfc::parse_mcap("RIFF....", "x.mcap"); }),
            "x.mcap: not an MCAP file (it does not begin with the MCAP magic)");
  // A byte changed in a message: a CRC, the compression or the frame's checks refuse the file.
  std::string damaged = bytes;
  damaged[bytes.size() / 3] = static_cast<char>(damaged[bytes.size() / 3] ^ 0x5a);
  const std::string error =
      error_of([&] { wmfc::parse_mcap(damaged, "damaged.mcap", "/camera/image_raw"); });
  EXPECT_EQ(error.rfind("damaged.mcap: ", 0), 0u) << error;
  EXPECT_NE(error.find("corrupt"), std::string::npos) << error;
}

}  // namespace

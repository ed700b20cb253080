// ROS 1 bags as video input (core/ros_bag.h), on a bag written by Debian's python3-rosbag
// (tests/core/write_ros_bag.py), never by wmfc: every pixel and time stamp against the writer's
// formula, each encoding, read_video and the live frame source on it, and the exact error of a
// missing topic, an unknown encoding, a message that is not an image and a truncated bag.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cstdlib>
#include <fstream>
#include <string>

#include "core/ros_bag.h"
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
using wmfc::test::TempDir;

namespace {

constexpr int kFrames = wmfc::test::kRecordedFrames;

class RosBag : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!wmfc::ros_bag_support())
      FAIL() << "this build has no ROS bag support (scripts/install_deps.sh installs it)";
    bag = dir.path / "inspection.bag";
    const std::string command = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                                "/tests/core/write_ros_bag.py " + bag.string() + " --frames " +
                                std::to_string(kFrames);
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
  }
  TempDir dir;
  fs::path bag;
};

TEST_F(RosBag, RawFramesInMessageOrderWithTheirHeaderStamps) {
  // The header's stamps, not the times the bag recorded.
  const wmfc::RecordedFrames rgb = wmfc::read_ros_bag(bag, "/camera/image_raw");
  expect_recorded_frames(rgb);
  // bgra8 and a lossless png give the same frames; mono8 the red channel in all three.
  expect_same_frames(wmfc::read_ros_bag(bag, "/camera/image_bgra"), rgb);
  expect_same_frames(wmfc::read_ros_bag(bag, "/camera/image/compressed"), rgb);
  const wmfc::RecordedFrames jpeg = wmfc::read_ros_bag(bag, "/camera/image/jpeg");
  const wmfc::RecordedFrames mono = wmfc::read_ros_bag(bag, "/camera/image_mono");
  for (int i = 0; i < kFrames; ++i) {
    cv::Mat jpeg_error;
    cv::absdiff(jpeg.frames[i], rgb.frames[i], jpeg_error);
    EXPECT_LT(cv::mean(jpeg_error)[0], 8.0) << i;
  }
  expect_red_channel(mono, rgb);
}

TEST_F(RosBag, ReadVideoAndTheLiveSourceReadTheTopic) {
  expect_read_video_and_live_source(bag, "/camera/image/compressed", "/camera/image_raw");
  // Probing (a manifest entry without fps) reads the stamps alone.
  const wmfc::VideoInfo info = wmfc::probe_video(bag, "/camera/image/jpeg");
  EXPECT_EQ(info.frames, kFrames);
  EXPECT_EQ(info.fps, 10.0);
}

TEST_F(RosBag, BadTopicsEncodingsAndFilesAreClearErrors) {
  const std::string topics =
      "/camera/image_raw, /camera/image_bgra, /camera/image_mono, /camera/image/compressed, "
      "/camera/image/jpeg, /camera/image_yuv";
  expect_topic_errors([&](const std::string& topic) { wmfc::read_ros_bag(bag, topic); },
                      bag.string(), topics, "");
  EXPECT_EQ(error_of([&] { wmfc::read_ros_bag(dir.path / "none.bag", "/camera/image_raw"); }),
            (dir.path / "none.bag").string() + ": ROS bag not found");

  // Cut inside its records: refused, never read as a shorter video.
  const fs::path cut = dir.path / "cut.bag";
  {
    std::ifstream in(bag, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  const std::string error = error_of([&] { wmfc::read_ros_bag(cut, "/camera/image_raw"); });
  EXPECT_EQ(error.rfind(cut.string() + ": truncated or corrupt ROS bag (", 0), 0u) << error;
}

TEST(FpsFromStamps, NeedsTwoIncreasingStamps) {
  EXPECT_EQ(wmfc::fps_from_stamps({50'000'000'000, 50'500'000'000, 51'000'000'000}, "b"), 2.0);
  EXPECT_EQ(error_of([] { wmfc::fps_from_stamps({1}, "b.bag /cam"); }),
            "b.bag /cam: 1 frame(s): a frame rate needs two time stamps; give fps in the manifest");
  EXPECT_EQ(error_of([] {
              wmfc::fps_from_stamps({7, 7}, "b");
            }),
            "b: the time stamps do not increase at frame 1; give fps in the manifest");
}

}  // namespace

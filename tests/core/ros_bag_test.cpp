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
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

constexpr int kFrames = 5, kWidth = 48, kHeight = 32;

// The writer's frame i as 8-bit BGR (write_ros_bag.py's formula).
cv::Mat expected_frame(int i) {
  cv::Mat bgr(kHeight, kWidth, CV_8UC3);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      bgr.at<cv::Vec3b>(y, x) = {static_cast<uchar>((5 * y) % 256),
                                 static_cast<uchar>((x + 5 * i) % 256),
                                 static_cast<uchar>((7 * x + 3 * y + 11 * i) % 256)};
    }
  }
  return bgr;
}

double max_difference(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_INF);
}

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
  const wmfc::BagFrames rgb = wmfc::read_ros_bag(bag, "/camera/image_raw");
  EXPECT_EQ(rgb.topic, "/camera/image_raw");
  ASSERT_EQ(rgb.frames.size(), static_cast<std::size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(rgb.frames[i].type(), CV_8UC3);
    EXPECT_EQ(max_difference(rgb.frames[i], expected_frame(i)), 0.0) << i;
    // The header's stamp, not the time the bag recorded (a second later).
    EXPECT_EQ(rgb.stamps_ns[i], 100'000'000'000 + i * 100'000'000) << i;
  }
  EXPECT_EQ(wmfc::fps_from_stamps(rgb.stamps_ns, "x"), 10.0);
  // bgra8 and a lossless png give the same frames; mono8 the red channel in all three.
  const wmfc::BagFrames bgra = wmfc::read_ros_bag(bag, "/camera/image_bgra");
  const wmfc::BagFrames png = wmfc::read_ros_bag(bag, "/camera/image/compressed");
  const wmfc::BagFrames jpeg = wmfc::read_ros_bag(bag, "/camera/image/jpeg");
  const wmfc::BagFrames mono = wmfc::read_ros_bag(bag, "/camera/image_mono");
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(max_difference(bgra.frames[i], rgb.frames[i]), 0.0) << i;
    EXPECT_EQ(max_difference(png.frames[i], rgb.frames[i]), 0.0) << i;
    cv::Mat jpeg_error;
    cv::absdiff(jpeg.frames[i], rgb.frames[i], jpeg_error);
    EXPECT_LT(cv::mean(jpeg_error)[0], 8.0) << i;
    cv::Mat channels[3];
    cv::split(mono.frames[i], channels);
    cv::Mat red[3];
    cv::split(rgb.frames[i], red);
    for (const cv::Mat& c : channels)
      EXPECT_EQ(max_difference(c, red[2]), 0.0) << i;
  }
}

TEST_F(RosBag, ReadVideoAndTheLiveSourceReadTheTopic) {
  wmfc::VideoReadOptions options;
  options.topic = "/camera/image/compressed";
  options.skip = 2;
  const wmfc::VideoClip clip = wmfc::read_video(bag, options);
  ASSERT_EQ(clip.frames.size(), 3u);  // frames 0, 2, 4
  EXPECT_EQ(clip.source_frames, kFrames);
  EXPECT_EQ(clip.fps, 5.0);  // 10 fps from the stamps, every second frame kept
  EXPECT_EQ(max_difference(clip.frames[1], expected_frame(2)), 0.0);
  options.fps = 4;  // the manifest's fps wins over the stamps
  EXPECT_NEAR(wmfc::read_video(bag, options).fps, 2.0, 1e-9);

  wmfc::FrameSourceOptions source_options;
  source_options.topic = "/camera/image_raw";
  const auto source = wmfc::open_frame_source(bag.string(), {}, source_options);
  EXPECT_EQ(source->fps(), 10.0);
  for (int i = 0; i < kFrames; ++i) {
    const auto frame = source->next();
    ASSERT_TRUE(frame.has_value()) << i;
    EXPECT_EQ(max_difference(*frame, expected_frame(i)), 0.0) << i;
  }
  EXPECT_FALSE(source->next().has_value());
}

TEST_F(RosBag, BadTopicsEncodingsAndFilesAreClearErrors) {
  const std::string b = bag.string();
  const std::string topics =
      "/camera/image_raw, /camera/image_bgra, /camera/image_mono, /camera/image/compressed, "
      "/camera/image/jpeg, /camera/image_yuv";
  EXPECT_EQ(error_of([&] { wmfc::read_ros_bag(bag); }),
            b + ": the bag has several image topics (" + topics +
                "); name one (topic in the manifest, --topic)");
  EXPECT_EQ(error_of([&] { wmfc::read_ros_bag(bag, "/camera/depth"); }),
            b + ": no messages on topic '/camera/depth' (image topics: " + topics + ")");
  EXPECT_EQ(error_of([&] { wmfc::read_ros_bag(bag, "/camera/image_yuv"); }),
            b + ": /camera/image_yuv message 0: image encoding 'yuv422' is not read (rgb8, bgr8, "
                "rgba8, bgra8, mono8)");
  EXPECT_EQ(error_of([&] { wmfc::read_ros_bag(bag, "/chatter"); }),
            b + ": /chatter message 0: message type std_msgs/String is not an image "
                "(sensor_msgs/Image, sensor_msgs/CompressedImage)");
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

// What the ROS 1 bag and the MCAP tests share (tests/core/ros_bag_test.cpp, mcap_test.cpp): the
// frames their writers compute (write_ros_bag.py and mcap_writer/write_mcap.mjs use the same
// formula and stamps) and the checks of read_video and the live frame source on a recording.
#pragma once

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <filesystem>
#include <functional>
#include <string>

#include "core/recording.h"
#include "core/video.h"
#include "pipeline/frame_source.h"
#include "tests/core/test_util.h"

namespace wmfc::test {

constexpr int kRecordedFrames = 5, kRecordedWidth = 48, kRecordedHeight = 32;

// The writers' frame i as 8-bit BGR: pixel (y, x) is RGB ((7x + 3y + 11i) mod 256,
// (x + 5i) mod 256, (5y) mod 256).
inline cv::Mat recorded_frame(int i) {
  cv::Mat bgr(kRecordedHeight, kRecordedWidth, CV_8UC3);
  for (int y = 0; y < kRecordedHeight; ++y) {
    for (int x = 0; x < kRecordedWidth; ++x) {
      bgr.at<cv::Vec3b>(y, x) = {static_cast<uchar>((5 * y) % 256),
                                 static_cast<uchar>((x + 5 * i) % 256),
                                 static_cast<uchar>((7 * x + 3 * y + 11 * i) % 256)};
    }
  }
  return bgr;
}

inline double max_difference(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_INF);
}

// `rgb` is /camera/image_raw with the writer's frames and their header stamps, 100 s + i / 10
// (the recorders logged them a second later).
inline void expect_recorded_frames(const RecordedFrames& rgb) {
  EXPECT_EQ(rgb.topic, "/camera/image_raw");
  ASSERT_EQ(rgb.frames.size(), static_cast<std::size_t>(kRecordedFrames));
  for (int i = 0; i < kRecordedFrames; ++i) {
    EXPECT_EQ(rgb.frames[i].type(), CV_8UC3);
    EXPECT_EQ(max_difference(rgb.frames[i], recorded_frame(i)), 0.0) << i;
    EXPECT_EQ(rgb.stamps_ns[i], 100'000'000'000 + i * 100'000'000) << i;
  }
  EXPECT_EQ(fps_from_stamps(rgb.stamps_ns, "x"), 10.0);
}

// The same frames, pixel for pixel, with the same stamps.
inline void expect_same_frames(const RecordedFrames& a, const RecordedFrames& b) {
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(max_difference(a.frames[i], b.frames[i]), 0.0) << a.topic << " " << i;
    EXPECT_EQ(a.stamps_ns[i], b.stamps_ns[i]) << a.topic << " " << i;
  }
}

// Each of mono's three channels is the red channel of the same frame of rgb.
inline void expect_red_channel(const RecordedFrames& mono, const RecordedFrames& rgb) {
  ASSERT_EQ(mono.frames.size(), rgb.frames.size());
  for (std::size_t i = 0; i < rgb.frames.size(); ++i) {
    cv::Mat channels[3], rgb_channels[3];
    cv::split(mono.frames[i], channels);
    cv::split(rgb.frames[i], rgb_channels);
    for (const cv::Mat& c : channels)
      EXPECT_EQ(max_difference(c, rgb_channels[2]), 0.0) << i;
  }
}

// read_video of `compressed` (every second frame; fps from the stamps, then the manifest's) and
// the live frame source on `raw` give the writer's frames.
inline void expect_read_video_and_live_source(const std::filesystem::path& file,
                                              const std::string& compressed,
                                              const std::string& raw) {
  VideoReadOptions options;
  options.topic = compressed;
  options.skip = 2;
  const VideoClip clip = read_video(file, options);
  ASSERT_EQ(clip.frames.size(), 3u);  // frames 0, 2, 4
  EXPECT_EQ(clip.source_frames, kRecordedFrames);
  EXPECT_EQ(clip.fps, 5.0);  // 10 fps from the stamps, every second frame kept
  EXPECT_EQ(max_difference(clip.frames[1], recorded_frame(2)), 0.0);
  options.fps = 4;  // the manifest's fps wins over the stamps
  EXPECT_NEAR(read_video(file, options).fps, 2.0, 1e-9);

  FrameSourceOptions source_options;
  source_options.topic = raw;
  const auto source = open_frame_source(file.string(), {}, source_options);
  EXPECT_EQ(source->fps(), 10.0);
  for (int i = 0; i < kRecordedFrames; ++i) {
    const auto frame = source->next();
    ASSERT_TRUE(frame.has_value()) << i;
    EXPECT_EQ(max_difference(*frame, recorded_frame(i)), 0.0) << i;
  }
  EXPECT_FALSE(source->next().has_value());
}

// The errors of `read(topic)`, a reader of the recording `file` whose image topics are `topics`,
// for no topic named, a topic it lacks, the encoding yuv422 on /camera/image_yuv and the
// std_msgs String messages of /chatter; `msg` is the message types' infix ("" in ROS 1, "msg/"
// in ROS 2).
inline void expect_topic_errors(const std::function<void(const std::string&)>& read,
                                const std::string& file, const std::string& topics,
                                const std::string& msg) {
  EXPECT_EQ(error_of([&] { read(""); }), file + ": the bag has several image topics (" + topics +
                                             "); name one (topic in the manifest, --topic)");
  EXPECT_EQ(error_of([&] { read("/camera/depth"); }),
            file + ": no messages on topic '/camera/depth' (image topics: " + topics + ")");
  EXPECT_EQ(error_of([&] { read("/camera/image_yuv"); }),
            file +
                ": /camera/image_yuv message 0: image encoding 'yuv422' is not read (rgb8, "
                "bgr8, rgba8, bgra8, mono8)");
  EXPECT_EQ(error_of([&] { read("/chatter"); }),
            file + ": /chatter message 0: message type std_msgs/" + msg +
                "String is not an image (sensor_msgs/" + msg + "Image, sensor_msgs/" + msg +
                "CompressedImage)");
}

}  // namespace wmfc::test

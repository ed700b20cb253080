// ROS 1 bags as video input: the frames of one image topic, in message order, with the
// messages' time stamps as the time axis (docs/runtime.md, "Inputs"). Read through Debian's
// rosbag_storage, an optional build component (CMake option WMFC_ROSBAG, on when the library
// is found); a build without it refuses a bag with "built without ROS bag support".
//
// Messages: sensor_msgs/Image with encoding rgb8, bgr8, rgba8, bgra8 or mono8 (any row step at
// least width × channels), and sensor_msgs/CompressedImage whose data is a whole JPEG or PNG
// (core/image.h: a torn one is refused, never decoded). The time stamp of a frame is its
// header's stamp, or the time the bag recorded the message when the header's is zero.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace wmfc {

struct BagFrames {
  std::string topic;                    // the topic read
  std::vector<cv::Mat> frames;          // BGR, CV_8UC3, in message order
  std::vector<std::int64_t> stamps_ns;  // nanoseconds (ROS time, exact), one per frame
};

// Whether this build reads ROS bags.
bool ros_bag_support();

// Whether `path` names a ROS 1 bag (extension .bag).
bool is_ros_bag(const std::filesystem::path& path);

// Every frame of `topic` in the bag at `path`; an empty topic: the bag's only image topic.
// DataError naming the file for a missing, truncated or corrupt bag, a topic that is not in it
// (the error lists its image topics), an empty topic name when the bag has no or several image
// topics, a message type or encoding it cannot read, a torn compressed frame, frames of changing
// size, and a build without ROS bag support.
BagFrames read_ros_bag(const std::filesystem::path& path, const std::string& topic = "");

// Frames per second from time stamps in nanoseconds: (n − 1) / (last − first), from the exact
// integer difference (10 fps stamps give exactly 10). DataError naming `what` when there are
// fewer than two stamps or they do not increase.
double fps_from_stamps(const std::vector<std::int64_t>& stamps_ns, const std::string& what);

}  // namespace wmfc

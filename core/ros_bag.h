// ROS 1 bags as video input (core/recording.h): the frames of one image topic, read through
// Debian's rosbag_storage, an optional build component (CMake option WMFC_ROSBAG, on when the
// library is found); a build without it refuses a bag with "built without ROS bag support".
// Messages: sensor_msgs/Image and sensor_msgs/CompressedImage (core/recording.h says which
// encodings), in the bag's time order.
#pragma once

#include <filesystem>
#include <string>

#include "core/recording.h"

namespace wmfc {

// Whether this build reads ROS bags.
bool ros_bag_support();

// Whether `path` names a ROS 1 bag (extension .bag).
bool is_ros_bag(const std::filesystem::path& path);

// Every frame of `topic` in the bag at `path`; an empty topic: the bag's only image topic.
// DataError naming the file for a missing, truncated or corrupt bag, a topic that is not in it
// (the error lists its image topics), an empty topic name when the bag has no or several image
// topics, a message type or encoding it cannot read, a torn compressed frame, frames of changing
// size, and a build without ROS bag support.
RecordedFrames read_ros_bag(const std::filesystem::path& path, const std::string& topic = "",
                            ImageMessages images = ImageMessages::kDecode);

}  // namespace wmfc

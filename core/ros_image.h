// sensor_msgs image messages as frames, shared by the bag reader (core/ros_bag.h) and the ROS
// node (pipeline/ros_node.h). Included only by sources built with Debian's ROS headers
// (WMFC_HAVE_ROSBAG); the bodies are in ros_bag.cpp.
#pragma once

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <opencv2/core.hpp>

#include <string>

namespace wmfc {

// A raw image, encoding rgb8, bgr8, rgba8, bgra8 or mono8 and any row step of at least
// width × channels, as 8-bit BGR (a copy). DataError naming `what` for another encoding, data
// shorter than step × height, and a frame too small to hold a dial (core/image.h).
cv::Mat image_message_frame(const sensor_msgs::Image& message, const std::string& what);

// A compressed image whose data is a whole JPEG or PNG, as 8-bit BGR; a torn one is refused
// (core/image.h decode_image), with a DataError naming `what` and the message's format.
cv::Mat compressed_message_frame(const sensor_msgs::CompressedImage& message,
                                 const std::string& what);

}  // namespace wmfc

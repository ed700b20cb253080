// sensor_msgs image messages as frames, shared by the bag reader (core/ros_bag.h) and the ROS
// node (pipeline/ros_node.h). Included only by sources built with Debian's ROS headers
// (WMFC_HAVE_ROSBAG); the bodies of the functions are in ros_bag.cpp.
#pragma once

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <opencv2/core.hpp>

#include <string>

#include "core/errors.h"

namespace wmfc {

// A raw image, encoding rgb8, bgr8, rgba8, bgra8 or mono8 and any row step of at least
// width × channels, as 8-bit BGR (a copy). DataError naming `what` for another encoding, data
// shorter than step × height, and a frame too small to hold a dial (core/image.h).
cv::Mat image_message_frame(const sensor_msgs::Image& message, const std::string& what);

// A compressed image whose data is a whole JPEG or PNG, as 8-bit BGR; a torn one is refused
// (core/image.h decode_image), with a DataError naming `what` and the message's format.
cv::Mat compressed_message_frame(const sensor_msgs::CompressedImage& message,
                                 const std::string& what);

// A frame and its header's stamp.
struct ImageMessage {
  cv::Mat frame;  // 8-bit BGR
  ros::Time stamp;
};

// A message of either image type through anything that has getDataType() and instantiate<M>() (a
// bag's rosbag::MessageInstance, a subscriber's topic_tools::ShapeShifter); DataError naming
// `what` for another type.
template <typename AnyMessage>
ImageMessage read_image_message(const AnyMessage& message, const std::string& what) {
  const std::string& type = message.getDataType();
  const std::string image_type = ros::message_traits::datatype<sensor_msgs::Image>();
  const std::string compressed_type = ros::message_traits::datatype<sensor_msgs::CompressedImage>();
  if (type == image_type) {
    const auto image = message.template instantiate<sensor_msgs::Image>();
    return {image_message_frame(*image, what), image->header.stamp};
  }
  if (type == compressed_type) {
    const auto image = message.template instantiate<sensor_msgs::CompressedImage>();
    return {compressed_message_frame(*image, what), image->header.stamp};
  }
  throw DataError(what + ": message type " + type + " is not an image (" + image_type + ", " +
                  compressed_type + ")");
}

}  // namespace wmfc

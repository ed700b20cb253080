// sensor_msgs image messages as frames, shared by the bag reader (core/ros_bag.h) and the ROS
// node (pipeline/ros_node.h): the ROS message types over core/recording.h's decoding. Included
// only by sources built with Debian's ROS headers (WMFC_HAVE_ROSBAG).
#pragma once

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <opencv2/core.hpp>

#include <string>
#include <string_view>

#include "core/errors.h"
#include "core/recording.h"

namespace wmfc {

// A raw image as 8-bit BGR (raw_image_to_bgr: the encodings it reads, its errors).
inline cv::Mat image_message_frame(const sensor_msgs::Image& m, const std::string& what) {
  return raw_image_to_bgr({m.width, m.height, m.step, m.encoding, m.data.data(), m.data.size()},
                          what);
}

// A compressed image whose data is a whole JPEG or PNG, as 8-bit BGR; a torn one is refused
// (compressed_image_to_bgr).
inline cv::Mat compressed_message_frame(const sensor_msgs::CompressedImage& m,
                                        const std::string& what) {
  return compressed_image_to_bgr(
      std::string_view(reinterpret_cast<const char*>(m.data.data()), m.data.size()), m.format,
      what);
}

// A frame (empty with ImageMessages::kStampsOnly) and its header's stamp.
struct ImageMessage {
  cv::Mat frame;  // 8-bit BGR
  ros::Time stamp;
};

// A message of either image type through anything that has getDataType() and instantiate<M>() (a
// bag's rosbag::MessageInstance, a subscriber's topic_tools::ShapeShifter); DataError naming
// `what` for another type.
template <typename AnyMessage>
ImageMessage read_image_message(const AnyMessage& message, const std::string& what,
                                ImageMessages images = ImageMessages::kDecode) {
  const bool decode = images == ImageMessages::kDecode;
  const std::string& type = message.getDataType();
  const std::string image_type = ros::message_traits::datatype<sensor_msgs::Image>();
  const std::string compressed_type = ros::message_traits::datatype<sensor_msgs::CompressedImage>();
  if (type == image_type) {
    const auto image = message.template instantiate<sensor_msgs::Image>();
    return {decode ? image_message_frame(*image, what) : cv::Mat(), image->header.stamp};
  }
  if (type == compressed_type) {
    const auto image = message.template instantiate<sensor_msgs::CompressedImage>();
    return {decode ? compressed_message_frame(*image, what) : cv::Mat(), image->header.stamp};
  }
  throw DataError(what + ": message type " + type + " is not an image (" + image_type + ", " +
                  compressed_type + ")");
}

}  // namespace wmfc

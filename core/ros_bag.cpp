#include "core/ros_bag.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <string_view>

#include "core/errors.h"
#include "core/image.h"

#ifdef WMFC_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "core/ros_image.h"
#endif

namespace fs = std::filesystem;

namespace wmfc {
namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCompressedType = "sensor_msgs/CompressedImage";

[[maybe_unused]] std::string frame_name(const fs::path& path, const std::string& topic,
                                        std::size_t index) {
  return path.string() + ": " + topic + " message " + std::to_string(index);
}

}  // namespace

#ifdef WMFC_HAVE_ROSBAG

cv::Mat image_message_frame(const sensor_msgs::Image& m, const std::string& what) {
  int channels = 0;
  int code = -1;  // cv::cvtColor code to BGR; -1: already BGR
  if (m.encoding == "bgr8") {
    channels = 3;
  } else if (m.encoding == "rgb8") {
    channels = 3, code = cv::COLOR_RGB2BGR;
  } else if (m.encoding == "bgra8") {
    channels = 4, code = cv::COLOR_BGRA2BGR;
  } else if (m.encoding == "rgba8") {
    channels = 4, code = cv::COLOR_RGBA2BGR;
  } else if (m.encoding == "mono8") {
    channels = 1, code = cv::COLOR_GRAY2BGR;
  } else {
    throw DataError(what + ": image encoding '" + m.encoding +
                    "' is not read (rgb8, bgr8, rgba8, bgra8, mono8)");
  }
  const std::size_t row = static_cast<std::size_t>(m.width) * channels;
  if (m.width == 0 || m.height == 0 || m.step < row ||
      m.data.size() < static_cast<std::size_t>(m.step) * m.height) {
    throw DataError(what + ": a " + std::to_string(m.width) + "x" + std::to_string(m.height) + " " +
                    m.encoding + " image with step " + std::to_string(m.step) + " needs " +
                    std::to_string(static_cast<std::size_t>(m.step) * m.height) +
                    " bytes, the message holds " + std::to_string(m.data.size()));
  }
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC(channels),
                     const_cast<std::uint8_t*>(m.data.data()), m.step);
  cv::Mat bgr;
  if (code < 0) {
    bgr = view.clone();
  } else {
    cv::cvtColor(view, bgr, code);
  }
  check_frame_size(bgr, what);
  return bgr;
}

cv::Mat compressed_message_frame(const sensor_msgs::CompressedImage& m, const std::string& what) {
  return decode_image(std::string_view(reinterpret_cast<const char*>(m.data.data()), m.data.size()),
                      what + " (" + m.format + ")");
}

#endif

namespace {

#ifdef WMFC_HAVE_ROSBAG

std::int64_t stamp_of(const ros::Time& header, const ros::Time& recorded) {
  return static_cast<std::int64_t>(header.isZero() ? recorded.toNSec() : header.toNSec());
}

#endif

}  // namespace

bool is_ros_bag(const fs::path& path) {
  return path.extension() == ".bag";
}

double fps_from_stamps(const std::vector<std::int64_t>& stamps, const std::string& what) {
  if (stamps.size() < 2) {
    throw DataError(what + ": " + std::to_string(stamps.size()) +
                    " frame(s): a frame rate needs two time stamps; give fps in the manifest");
  }
  for (std::size_t i = 1; i < stamps.size(); ++i) {
    if (!(stamps[i] > stamps[i - 1])) {
      throw DataError(what + ": the time stamps do not increase at frame " + std::to_string(i) +
                      "; give fps in the manifest");
    }
  }
  return static_cast<double>(stamps.size() - 1) * 1e9 /
         static_cast<double>(stamps.back() - stamps.front());
}

#ifdef WMFC_HAVE_ROSBAG

bool ros_bag_support() {
  return true;
}

BagFrames read_ros_bag(const fs::path& path, const std::string& topic) {
  if (!fs::exists(path)) throw DataError(path.string() + ": ROS bag not found");
  BagFrames out;
  try {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Read);
    std::vector<std::string> image_topics;
    {
      rosbag::View all(bag);
      for (const rosbag::ConnectionInfo* c : all.getConnections()) {
        if ((c->datatype == kImageType || c->datatype == kCompressedType) &&
            std::find(image_topics.begin(), image_topics.end(), c->topic) == image_topics.end()) {
          image_topics.push_back(c->topic);
        }
      }
    }
    std::string list;
    for (const auto& t : image_topics)
      list += (list.empty() ? "" : ", ") + t;
    if (topic.empty()) {
      if (image_topics.size() != 1) {
        throw DataError(path.string() + ": " +
                        (image_topics.empty() ? std::string("the bag has no image topic")
                                              : "the bag has several image topics (" + list +
                                                    "); name one (topic in the manifest, "
                                                    "--topic)"));
      }
      out.topic = image_topics.front();
    } else {
      out.topic = topic;
    }
    rosbag::View view(bag, rosbag::TopicQuery(out.topic));
    if (view.size() == 0) {
      throw DataError(path.string() + ": no messages on topic '" + out.topic +
                      "' (image topics: " + (list.empty() ? std::string("none") : list) + ")");
    }
    for (const rosbag::MessageInstance& m : view) {
      const std::string what = frame_name(path, out.topic, out.frames.size());
      const auto [frame, header_stamp] = read_image_message(m, what);
      const std::int64_t stamp = stamp_of(header_stamp, m.getTime());
      if (!out.frames.empty() && frame.size() != out.frames.front().size()) {
        throw DataError(what + ": frame size " + std::to_string(frame.cols) + "x" +
                        std::to_string(frame.rows) + " differs from the first frame's " +
                        std::to_string(out.frames.front().cols) + "x" +
                        std::to_string(out.frames.front().rows));
      }
      out.frames.push_back(frame);
      out.stamps_ns.push_back(stamp);
    }
  } catch (const rosbag::BagException& e) {
    throw DataError(path.string() + ": truncated or corrupt ROS bag (" + e.what() + ")");
  } catch (const ros::Exception& e) {
    throw DataError(path.string() + ": unreadable message in the ROS bag (" + e.what() + ")");
  }
  return out;
}

#else

bool ros_bag_support() {
  return false;
}

BagFrames read_ros_bag(const fs::path& path, const std::string&) {
  throw DataError(path.string() +
                  ": this wmfc was built without ROS bag support (install librosbag-dev and "
                  "libsensor-msgs-dev, scripts/install_deps.sh, and rebuild)");
}

#endif

}  // namespace wmfc

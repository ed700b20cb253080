#include "core/ros_bag.h"

#include <algorithm>
#include <string_view>

#include "core/errors.h"

#ifdef WMFC_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#endif

namespace fs = std::filesystem;

namespace wmfc {

bool is_ros_bag(const fs::path& path) {
  return path.extension() == ".bag";
}

#ifdef WMFC_HAVE_ROSBAG

namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCompressedType = "sensor_msgs/CompressedImage";

std::int64_t stamp_of(const ros::Time& header, const ros::Time& recorded) {
  return static_cast<std::int64_t>(header.isZero() ? recorded.toNSec() : header.toNSec());
}

}  // namespace

bool ros_bag_support() {
  return true;
}

RecordedFrames read_ros_bag(const fs::path& path, const std::string& topic, ImageMessages images) {
  const bool decode = images == ImageMessages::kDecode;
  if (!fs::exists(path)) throw DataError(path.string() + ": ROS bag not found");
  RecordedFrames out;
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
    out.topic = choose_image_topic(image_topics, topic, path.string());
    rosbag::View view(bag, rosbag::TopicQuery(out.topic));
    if (view.size() == 0) throw_no_messages(image_topics, out.topic, path.string());
    for (const rosbag::MessageInstance& m : view) {
      const std::string what = message_name(path.string(), out.topic, out.frames.size());
      if (m.getDataType() == kImageType) {
        const auto image = m.instantiate<sensor_msgs::Image>();
        add_frame(out,
                  decode
                      ? raw_image_to_bgr({image->width, image->height, image->step, image->encoding,
                                          image->data.data(), image->data.size()},
                                         what)
                      : cv::Mat(),
                  stamp_of(image->header.stamp, m.getTime()), what);
      } else if (m.getDataType() == kCompressedType) {
        const auto image = m.instantiate<sensor_msgs::CompressedImage>();
        add_frame(out,
                  decode ? compressed_image_to_bgr(
                               std::string_view(reinterpret_cast<const char*>(image->data.data()),
                                                image->data.size()),
                               image->format, what)
                         : cv::Mat(),
                  stamp_of(image->header.stamp, m.getTime()), what);
      } else {
        throw DataError(what + ": message type " + m.getDataType() + " is not an image (" +
                        kImageType + ", " + kCompressedType + ")");
      }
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

RecordedFrames read_ros_bag(const fs::path& path, const std::string&, ImageMessages) {
  throw DataError(path.string() +
                  ": this wmfc was built without ROS bag support (install librosbag-dev and "
                  "libsensor-msgs-dev, scripts/install_deps.sh, and rebuild)");
}

#endif

}  // namespace wmfc

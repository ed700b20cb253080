#include "core/ros_bag.h"

#include <algorithm>

#include "core/errors.h"

#ifdef WMFC_HAVE_ROSBAG
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "core/ros_image.h"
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
      const std::string what = message_name(path.string(), out.topic, out.stamps_ns.size());
      const auto [frame, header_stamp] = read_image_message(m, what, images);
      add_frame(out, frame, stamp_of(header_stamp, m.getTime()), what);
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

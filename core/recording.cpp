#include "core/recording.h"

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "core/mcap.h"
#include "core/ros_bag.h"

namespace fs = std::filesystem;

namespace wmfc {
namespace {

// Wider or taller than any camera: refused before OpenCV's int sizes could overflow.
constexpr std::uint32_t kMaxSide = 1u << 16;

std::string joined(const std::vector<std::string>& topics) {
  std::string list;
  for (const auto& t : topics)
    list += (list.empty() ? "" : ", ") + t;
  return list;
}

}  // namespace

bool is_recording(const fs::path& path) {
  return is_ros_bag(path) || is_mcap(path);
}

RecordedFrames read_recording(const fs::path& path, const std::string& topic) {
  return is_mcap(path) ? read_mcap(path, topic) : read_ros_bag(path, topic);
}

RecordedFrames read_recording_stamps(const fs::path& path, const std::string& topic) {
  return is_mcap(path) ? read_mcap(path, topic, ImageMessages::kStampsOnly)
                       : read_ros_bag(path, topic, ImageMessages::kStampsOnly);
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

cv::Mat raw_image_to_bgr(const RawImageMessage& m, const std::string& what) {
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
  if (m.width > kMaxSide || m.height > kMaxSide) {
    throw DataError(what + ": a " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                    " image: more than " + std::to_string(kMaxSide) + " pixels a side");
  }
  const std::size_t row = static_cast<std::size_t>(m.width) * channels;
  const std::size_t needed = static_cast<std::size_t>(m.step) * m.height;
  if (m.width == 0 || m.height == 0 || m.step < row || m.size < needed) {
    throw DataError(what + ": a " + std::to_string(m.width) + "x" + std::to_string(m.height) + " " +
                    m.encoding + " image with step " + std::to_string(m.step) + " needs " +
                    std::to_string(needed) + " bytes, the message holds " + std::to_string(m.size));
  }
  const cv::Mat view(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC(channels),
                     const_cast<std::uint8_t*>(m.data), m.step);
  cv::Mat bgr;
  if (code < 0) {
    bgr = view.clone();
  } else {
    cv::cvtColor(view, bgr, code);
  }
  check_frame_size(bgr, what);
  return bgr;
}

cv::Mat compressed_image_to_bgr(std::string_view data, const std::string& format,
                                const std::string& what) {
  return decode_image(data, what + " (" + format + ")");
}

std::string choose_image_topic(const std::vector<std::string>& image_topics,
                               const std::string& topic, const std::string& file) {
  if (!topic.empty()) return topic;
  if (image_topics.size() == 1) return image_topics.front();
  throw DataError(file + ": " +
                  (image_topics.empty()
                       ? std::string("the bag has no image topic")
                       : "the bag has several image topics (" + joined(image_topics) +
                             "); name one (topic in the manifest, --topic)"));
}

void throw_no_messages(const std::vector<std::string>& image_topics, const std::string& topic,
                       const std::string& file) {
  throw DataError(file + ": no messages on topic '" + topic + "' (image topics: " +
                  (image_topics.empty() ? std::string("none") : joined(image_topics)) + ")");
}

void add_frame(RecordedFrames& out, cv::Mat frame, std::int64_t stamp_ns, const std::string& what) {
  out.stamps_ns.push_back(stamp_ns);
  if (frame.empty()) return;
  if (!out.frames.empty() && frame.size() != out.frames.front().size()) {
    throw DataError(what + ": frame size " + std::to_string(frame.cols) + "x" +
                    std::to_string(frame.rows) + " differs from the first frame's " +
                    std::to_string(out.frames.front().cols) + "x" +
                    std::to_string(out.frames.front().rows));
  }
  out.frames.push_back(std::move(frame));
}

std::string message_name(const std::string& file, const std::string& topic, std::size_t index) {
  return file + ": " + topic + " message " + std::to_string(index);
}

}  // namespace wmfc

// Robot recordings as video input: the frames of one image topic of a ROS 1 bag (.bag,
// core/ros_bag.h) or a ROS 2 bag in MCAP (.mcap, core/mcap.h), in message order, with the
// messages' time stamps as the time axis (docs/runtime.md, "Inputs"). This header is what the
// two readers share: what they return, the image messages they decode and how a topic is chosen.
//
// Image messages: sensor_msgs Image with encoding rgb8, bgr8, rgba8, bgra8 or mono8 (any row
// step at least width × channels), and CompressedImage whose data is a whole JPEG or PNG
// (core/image.h: a torn one is refused, never decoded). A frame's time stamp is its header's
// stamp, or the time the recorder logged the message when the header's is zero.
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace wmfc {

struct RecordedFrames {
  std::string topic;                    // the topic read
  std::vector<cv::Mat> frames;          // BGR, CV_8UC3, in message order
  std::vector<std::int64_t> stamps_ns;  // nanoseconds (exact), one per frame
};

// Whether `path` names a robot recording this build knows the format of (.bag or .mcap).
bool is_recording(const std::filesystem::path& path);

// Every frame of `topic` in the recording at `path` (read_ros_bag or read_mcap by extension); an
// empty topic: the recording's only image topic.
RecordedFrames read_recording(const std::filesystem::path& path, const std::string& topic = "");

// Only the time stamps of those frames (`frames` stays empty): the topic, the messages' type and
// (MCAP) message encoding are checked as read_recording checks them; their images are neither
// decoded nor checked.
RecordedFrames read_recording_stamps(const std::filesystem::path& path,
                                     const std::string& topic = "");

// What a reader does with each image message.
enum class ImageMessages { kDecode, kStampsOnly };

// Frames per second from time stamps in nanoseconds: (n − 1) / (last − first), from the exact
// integer difference (10 fps stamps give exactly 10). DataError naming `what` when there are
// fewer than two stamps or they do not increase.
double fps_from_stamps(const std::vector<std::int64_t>& stamps_ns, const std::string& what);

// The fields of a raw sensor_msgs Image message, its pixel bytes not copied.
struct RawImageMessage {
  std::uint32_t width = 0, height = 0, step = 0;
  std::string encoding;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

// A raw image as 8-bit BGR. DataError "<what>: …" for an encoding not in the list above, a step
// shorter than a row, fewer bytes than step × height, or a frame too small (check_frame_size).
cv::Mat raw_image_to_bgr(const RawImageMessage& image, const std::string& what);

// A CompressedImage's data as 8-bit BGR (decode_image; `format` names it in errors).
cv::Mat compressed_image_to_bgr(std::string_view data, const std::string& format,
                                const std::string& what);

// The topic to read: `topic`, or when it is empty the recording's only image topic. DataError
// naming `file` when it is empty and the recording has no or several image topics.
std::string choose_image_topic(const std::vector<std::string>& image_topics,
                               const std::string& topic, const std::string& file);

// DataError "<file>: no messages on topic 'T' (image topics: …)".
[[noreturn]] void throw_no_messages(const std::vector<std::string>& image_topics,
                                    const std::string& topic, const std::string& file);

// Appends a frame and its stamp; DataError naming `what` when its size differs from the first
// frame's. An empty frame (ImageMessages::kStampsOnly) appends only the stamp.
void add_frame(RecordedFrames& out, cv::Mat frame, std::int64_t stamp_ns, const std::string& what);

// "<file>: <topic> message <index>", how the readers name a message in errors.
std::string message_name(const std::string& file, const std::string& topic, std::size_t index);

}  // namespace wmfc

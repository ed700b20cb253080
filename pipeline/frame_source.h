// Where `wmfc monitor` reads frames from, one at a time, as they arrive: a video file, a folder
// of .png/.jpg frames, a camera device (/dev/videoN), a stream URL OpenCV opens (rtsp://, http://;
// reconnected when it drops out) or raw frames on standard input ("-"; layout in docs/runtime.md).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace wmfc {

// Raw frames on stdin: width·height·channels bytes per frame, rows top to bottom, no header.
struct RawFrameFormat {
  int width = 0;  // > 0
  int height = 0;
  std::string pixel_format = "bgr24";  // bgr24 | rgb24 | gray8
};

// "640x360" → {640, 360}; UsageError naming `option` otherwise, and for frames larger than
// kMaxRawSide a side or kMaxRawPixels in all (8K video, 7680x4320, is within both).
constexpr std::int64_t kMaxRawSide = 16384;
constexpr std::int64_t kMaxRawPixels = std::int64_t{8192} * 8192;
RawFrameFormat parse_raw_size(const std::string& text, const std::string& option);

// A stream URL's dropout that the source reconnected across.
struct StreamGap {
  double seconds = 0;  // from the arrival of the last frame before it to that of the first after
  // From the last frame before it to the start of the open that succeeded: the time no connection
  // stood. The rest of `seconds` is that open (FFmpeg reads ~20 frames to find the frame rate,
  // then hands them over).
  double down_s = 0;
  int reconnects = 0;  // opens tried, the one that succeeded included
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame as 8-bit BGR, or nothing at the end of the stream (also when a stop signal
  // interrupted a blocking read). DataError naming the source when a frame is broken.
  virtual std::optional<cv::Mat> next() = 0;
  // Frames per second the source reports; 0 when it has none (stdin, frame folders).
  virtual double fps() const = 0;
  // The source as the user gave it, for messages.
  virtual const std::string& name() const = 0;
  // The gap just before the frame next() last returned, once (stream URLs); nothing otherwise.
  virtual std::optional<StreamGap> take_gap() { return std::nullopt; }
};

// Delay before the k-th reopen of a stream that dropped out (k = 1, 2, …): none for the first,
// then 0.1 s doubling up to 2 s (0.1, 0.2, 0.4, 0.8, 1.6, 2, 2, … s).
double reconnect_delay_s(int attempt);

// How long a live source may keep the next frame waiting.
struct FrameSourceOptions {
  // Seconds without a byte on stdin (or, for a stream URL, without a frame from FFmpeg, however
  // many reconnects were tried: FFmpeg's open and read timeouts) after which next() throws
  // DataError "the stream stalled"; 0 = wait, and reconnect, as long as it takes. Files, folders
  // and cameras are read as they come.
  double frame_timeout_s = 0;
  std::string topic;  // a ROS bag's image topic, .bag or .mcap (--topic); empty = its only one
  // A stream URL that drops out is reopened (`wmfc monitor`); false: a read that fails before the
  // frame timeout is the stream's end (`wmfc read`).
  bool reconnect = false;
};

// `spec`: "-" for stdin (`raw` gives the layout), a path to a video file, a frame folder, a robot
// recording (.bag, .mcap: `options.topic`, frames in message order, fps from the stamps) or a
// /dev/videoN device, or a URL with "://". DataError naming `spec` when it cannot be opened;
// UsageError when "-" is given without a raw size. With options.reconnect, a URL that fails to
// give a frame is reopened (reconnect_delay_s), unless it reported a frame count and that many
// frames came (its end); the first frame after a reopen comes with a take_gap().
std::unique_ptr<FrameSource> open_frame_source(const std::string& spec, const RawFrameFormat& raw,
                                               const FrameSourceOptions& options = {});

}  // namespace wmfc

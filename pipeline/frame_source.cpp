#include "pipeline/frame_source.h"

#include <poll.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <thread>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/image.h"
#include "core/interrupt.h"
#include "core/recording.h"
#include "core/text.h"
#include "core/video.h"

namespace wmfc {
namespace fs = std::filesystem;

RawFrameFormat parse_raw_size(const std::string& text, const std::string& option) {
  const auto [width, height] = parse_resolution(text, option);
  // Each frame is allocated before it is read: a typo must not ask for terabytes.
  if (width > kMaxRawSide || height > kMaxRawSide || width * height > kMaxRawPixels) {
    throw UsageError(option + ": at most " + std::to_string(kMaxRawSide) + " pixels a side and " +
                     std::to_string(kMaxRawPixels) + " pixels a frame, got '" + text + "'");
  }
  RawFrameFormat raw;
  raw.width = static_cast<int>(width);
  raw.height = static_cast<int>(height);
  return raw;
}

namespace {

// Gray and BGRA captures become BGR, the frame type InspectionEngine takes (as in read_video).
cv::Mat to_bgr(const cv::Mat& frame) {
  cv::Mat bgr = frame;
  if (frame.channels() == 1) cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
  if (frame.channels() == 4) cv::cvtColor(frame, bgr, cv::COLOR_BGRA2BGR);
  return bgr;
}

std::string seconds_text(double s) {
  return fmt::format("{} s", s);
}

double seconds_between(std::chrono::steady_clock::time_point start,
                       std::chrono::steady_clock::time_point end) {
  return std::chrono::duration<double>(end - start).count();
}

// Opens `name` with FFmpeg's open and read timeouts when `open_timeout_s` > 0.
bool open_capture(cv::VideoCapture& capture, const std::string& name, int api,
                  double open_timeout_s, double read_timeout_s) {
  if (open_timeout_s > 0) {
    const auto ms = [](double s) { return std::max(1, static_cast<int>(std::llround(s * 1000))); };
    capture.open(name, api,
                 {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, ms(open_timeout_s),
                  cv::CAP_PROP_READ_TIMEOUT_MSEC, ms(read_timeout_s)});
  } else {
    capture.open(name, api);
  }
  return capture.isOpened();
}

cv::VideoCapture open_or_throw(const std::string& name, int api, double timeout_s) {
  cv::VideoCapture capture;
  if (!open_capture(capture, name, api, timeout_s, timeout_s)) {
    throw DataError(name + ": cannot open as a video, camera or stream (OpenCV back ends: " +
                    "FFmpeg for files and URLs, V4L2 for /dev/video*)");
  }
  return capture;
}

// What a capture reports: frames per second (0 when none or absurd) and frame count (0: none).
double capture_fps(const cv::VideoCapture& capture) {
  const double fps = capture.get(cv::CAP_PROP_FPS);
  return fps > 0 && fps <= 1000 ? fps : 0;  // cameras and streams often report none
}
std::int64_t capture_frame_count(const cv::VideoCapture& capture) {
  return std::max<std::int64_t>(0,
                                static_cast<std::int64_t>(capture.get(cv::CAP_PROP_FRAME_COUNT)));
}

// A video file (`api` CAP_FFMPEG, whose frame count is checked at its end) or a camera.
class CaptureSource final : public FrameSource {
 public:
  CaptureSource(std::string spec, int api)
      : name_(std::move(spec)), capture_(open_or_throw(name_, api, 0)) {
    fps_ = capture_fps(capture_);
    if (api == cv::CAP_FFMPEG) expected_ = capture_frame_count(capture_);
  }
  std::optional<cv::Mat> next() override {
    cv::Mat frame;
    if (!capture_.read(frame) || frame.empty()) {
      // A video file whose container promises more frames than decode (one of slack, as
      // read_video allows) is truncated: its end is not the inspection's end.
      if (expected_ > 0 && index_ < expected_ - 1 && !stop_signal_received()) {
        throw DataError(name_ + ": truncated or corrupt: decoding stopped at frame " +
                        std::to_string(index_) + " of " + std::to_string(expected_));
      }
      return std::nullopt;
    }
    ++index_;
    return to_bgr(frame);
  }
  double fps() const override { return fps_; }
  const std::string& name() const override { return name_; }

 private:
  std::string name_;
  cv::VideoCapture capture_;
  double fps_ = 0;
  std::int64_t index_ = 0;
  std::int64_t expected_ = 0;  // frames a video file's container promises; 0: unknown
};

// A stream URL (the first OpenCV back end that opens it, FFmpeg's for rtsp://, which then reopens
// it). `reconnect`: a read that fails is a dropout, reopened with reconnect_delay_s between tries
// until `timeout_s` (0: forever) have passed since the last frame, unless the stream reported a
// frame count and that many came (one of slack, as for files): then it is the stream's end.
// Without: a read that fails is the end, or the stall once `timeout_s` (> 0) have passed.
class StreamSource final : public FrameSource {
 public:
  StreamSource(std::string spec, double timeout_s, bool reconnect)
      : name_(std::move(spec)),
        timeout_s_(timeout_s),
        reconnect_(reconnect),
        capture_(open_or_throw(name_, cv::CAP_ANY, timeout_s_)),
        last_frame_(std::chrono::steady_clock::now()) {
    fps_ = capture_fps(capture_);
    expected_ = capture_frame_count(capture_);
    api_ = static_cast<int>(capture_.get(cv::CAP_PROP_BACKEND));
  }
  std::optional<cv::Mat> next() override {
    int reconnects = 0;
    for (;;) {
      cv::Mat frame;
      if (capture_.read(frame) && !frame.empty()) {
        const auto now = std::chrono::steady_clock::now();
        if (reconnects > 0) {
          gap_ = StreamGap{seconds_between(last_frame_, now),
                           seconds_between(last_frame_, reopened_), reconnects};
        }
        last_frame_ = now;
        ++index_;
        return to_bgr(frame);
      }
      if (stop_signal_received()) return std::nullopt;
      if (!reconnect_) {
        if (time_left() > 0) return std::nullopt;
        throw stalled(0);
      }
      if (expected_ > 0 && index_ >= expected_ - 1) return std::nullopt;
      if (!reopen(reconnects)) return std::nullopt;
    }
  }
  double fps() const override { return fps_; }
  const std::string& name() const override { return name_; }
  std::optional<StreamGap> take_gap() override { return std::exchange(gap_, std::nullopt); }

 private:
  // Tries reopening after the backoff delay until one open succeeds (true), a stop signal
  // comes (false), or the frame timeout since the last frame has passed (DataError).
  // `reconnects`: opens tried since the last frame, this one's counted in.
  bool reopen(int& reconnects) {
    for (;;) {
      const double delay = reconnect_delay_s(reconnects + 1);
      const auto start = std::chrono::steady_clock::now();
      while (seconds_between(start, std::chrono::steady_clock::now()) < delay && time_left() > 0) {
        if (stop_signal_received()) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      const double left = time_left();
      if (!(left > 0)) throw stalled(reconnects);
      ++reconnects;
      spdlog::warn("{}: no frame after {} frames; reconnecting (try {})", name_, index_,
                   reconnects);
      reopened_ = std::chrono::steady_clock::now();
      if (open_capture(capture_, name_, api_, timeout_s_ > 0 ? left : 0, timeout_s_)) {
        return true;
      }
      if (stop_signal_received()) return false;
    }
  }
  DataError stalled(int reconnects) const {
    return DataError(
        fmt::format("{}: the stream stalled: no frame for {} after {} frames (--frame-timeout){}",
                    name_, seconds_text(timeout_s_), index_,
                    reconnects > 0 ? fmt::format(", {} reconnects tried", reconnects) : ""));
  }
  // Seconds until the frame timeout since the last frame; +inf without a timeout.
  double time_left() const {
    if (!(timeout_s_ > 0)) return std::numeric_limits<double>::infinity();
    return timeout_s_ - seconds_between(last_frame_, std::chrono::steady_clock::now());
  }

  std::string name_;
  double timeout_s_;
  bool reconnect_;
  cv::VideoCapture capture_;
  int api_ = cv::CAP_ANY;  // the back end that opened it, which reopens it
  std::chrono::steady_clock::time_point last_frame_;  // or the open, before the first frame
  std::chrono::steady_clock::time_point reopened_;    // the start of the last open tried
  double fps_ = 0;
  std::int64_t index_ = 0;     // frames read, over every connection
  std::int64_t expected_ = 0;  // frames the stream's first connection promised; 0: none
  std::optional<StreamGap> gap_;
};

class FolderSource final : public FrameSource {
 public:
  explicit FolderSource(std::string spec) : name_(std::move(spec)), files_(frame_files(name_)) {
    if (files_.empty()) throw DataError(name_ + ": folder holds no .png/.jpg frames");
  }
  std::optional<cv::Mat> next() override {
    if (index_ >= files_.size()) return std::nullopt;
    const fs::path& file = files_[index_];
    cv::Mat frame = read_image(file, file.string() + ": frame " + std::to_string(index_));
    ++index_;
    return frame;
  }
  double fps() const override { return 0; }
  const std::string& name() const override { return name_; }

 private:
  std::string name_;
  std::vector<fs::path> files_;
  std::size_t index_ = 0;
};

// A robot recording's image topic, read whole when opened (core/recording.h).
class RecordingSource final : public FrameSource {
 public:
  RecordingSource(std::string spec, const std::string& topic)
      : name_(std::move(spec)), bag_(read_recording(name_, topic)) {
    if (bag_.stamps_ns.size() >= 2)
      fps_ = fps_from_stamps(bag_.stamps_ns, name_ + " " + bag_.topic);
  }
  std::optional<cv::Mat> next() override {
    if (index_ >= bag_.frames.size()) return std::nullopt;
    return bag_.frames[index_++];
  }
  double fps() const override { return fps_; }
  const std::string& name() const override { return name_; }

 private:
  std::string name_;
  RecordedFrames bag_;
  double fps_ = 0;
  std::size_t index_ = 0;
};

class RawStdinSource final : public FrameSource {
 public:
  RawStdinSource(const RawFrameFormat& raw, double timeout_s) : raw_(raw), timeout_s_(timeout_s) {
    if (raw_.pixel_format == "bgr24" || raw_.pixel_format == "rgb24") {
      channels_ = 3;
    } else if (raw_.pixel_format == "gray8") {
      channels_ = 1;
    } else {
      throw UsageError("--raw-format: expected bgr24, rgb24 or gray8, got '" + raw_.pixel_format +
                       "'");
    }
    if (raw_.width <= 0 || raw_.height <= 0) {
      throw UsageError("--source -: raw frames on stdin need --raw-size WIDTHxHEIGHT");
    }
  }
  std::optional<cv::Mat> next() override {
    cv::Mat frame(raw_.height, raw_.width, channels_ == 3 ? CV_8UC3 : CV_8UC1);
    const std::size_t size = frame.total() * frame.elemSize();
    std::size_t got = 0;
    while (got < size) {
      if (!wait_for_bytes(got, size)) return std::nullopt;
      const ssize_t n = ::read(STDIN_FILENO, frame.data + got, size - got);
      if (n == 0) break;
      if (n < 0) {
        if (errno == EINTR && !stop_signal_received()) continue;
        if (errno == EINTR) return std::nullopt;
        throw DataError(name_ + ": cannot read frame " + std::to_string(index_) + ": " +
                        std::strerror(errno));
      }
      got += static_cast<std::size_t>(n);
    }
    if (got == 0) return std::nullopt;
    if (got < size) {
      throw DataError(name_ + ": the stream ended inside frame " + std::to_string(index_) + " (" +
                      std::to_string(got) + " of " + std::to_string(size) + " bytes of a " +
                      std::to_string(raw_.width) + "x" + std::to_string(raw_.height) + " " +
                      raw_.pixel_format + " frame)");
    }
    ++index_;
    if (raw_.pixel_format == "rgb24") cv::cvtColor(frame, frame, cv::COLOR_RGB2BGR);
    return to_bgr(frame);
  }
  double fps() const override { return 0; }
  const std::string& name() const override { return name_; }

 private:
  // Waits for stdin to have bytes, at most the frame timeout: false on a stop signal, DataError
  // on a stall. `got` of `size` bytes of the current frame have arrived.
  bool wait_for_bytes(std::size_t got, std::size_t size) const {
    if (!(timeout_s_ > 0)) return true;
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(timeout_s_));
    for (;;) {
      if (stop_signal_received()) return false;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      pollfd p{STDIN_FILENO, POLLIN, 0};
      const int ready = ::poll(&p, 1, static_cast<int>(std::max<std::int64_t>(0, left.count())));
      if (ready > 0) return true;
      if (ready < 0 && errno == EINTR) continue;
      if (ready < 0) return true;  // read() reports the error
      if (stop_signal_received()) return false;
      throw DataError(fmt::format(
          "{}: the stream stalled: no bytes for {} (--frame-timeout) {}", name_,
          seconds_text(timeout_s_),
          got == 0 ? fmt::format("after {} frames", index_)
                   : fmt::format("inside frame {} ({} of {} bytes)", index_, got, size)));
    }
  }

  RawFrameFormat raw_;
  double timeout_s_;
  std::string name_ = "stdin";
  int channels_ = 3;
  std::int64_t index_ = 0;
};

}  // namespace

double reconnect_delay_s(int attempt) {
  if (attempt <= 1) return 0;
  return std::min(2.0, 0.1 * std::pow(2.0, std::min(attempt - 2, 30)));
}

std::unique_ptr<FrameSource> open_frame_source(const std::string& spec, const RawFrameFormat& raw,
                                               const FrameSourceOptions& options) {
  if (!(options.frame_timeout_s >= 0) || options.frame_timeout_s > 86400) {
    throw UsageError(fmt::format("--frame-timeout: must be in [0, 86400] seconds, got {}",
                                 options.frame_timeout_s));
  }
  if (spec == "-") return std::make_unique<RawStdinSource>(raw, options.frame_timeout_s);
  if (spec.find("://") != std::string::npos) {
    return std::make_unique<StreamSource>(spec, options.frame_timeout_s, options.reconnect);
  }
  if (!fs::exists(spec)) throw DataError(spec + ": no such video, frame folder or device");
  if (fs::is_directory(spec)) return std::make_unique<FolderSource>(spec);
  if (is_recording(spec)) return std::make_unique<RecordingSource>(spec, options.topic);
  if (spec.rfind("/dev/", 0) == 0) return std::make_unique<CaptureSource>(spec, cv::CAP_V4L2);
  std::error_code ec;
  if (fs::is_regular_file(spec) && fs::file_size(spec, ec) == 0 && !ec) {
    throw DataError(spec + ": empty file (0 bytes), not a video");
  }
  return std::make_unique<CaptureSource>(spec, cv::CAP_FFMPEG);
}

}  // namespace wmfc

#include "core/video.h"

#include <algorithm>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/recording.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

bool is_image(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg";
}

void check_options(const fs::path& path, const VideoReadOptions& o) {
  if (o.skip < 1)
    throw DataError(path.string() + ": frame skip must be >= 1, got " + std::to_string(o.skip));
  if ((o.width > 0) != (o.height > 0) || o.width < 0 || o.height < 0) {
    throw DataError(path.string() + ": resize needs both width and height > 0");
  }
}

// Applies skip/trim/resize to one decoded frame; returns false when reading can stop.
struct FrameSink {
  const fs::path& path;
  const VideoReadOptions& options;
  VideoClip& clip;
  cv::Size first_size;

  bool push(const cv::Mat& frame, int index) {
    if (frame.empty())
      throw DataError(path.string() + ": frame " + std::to_string(index) + " is empty");
    if (clip.source_frames == 0) {
      check_frame_size(frame, path.string() + ": frame " + std::to_string(index));
      first_size = frame.size();
    } else if (frame.size() != first_size) {
      throw DataError(path.string() + ": frame " + std::to_string(index) + " is " +
                      std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                      ", earlier frames are " + std::to_string(first_size.width) + "x" +
                      std::to_string(first_size.height));
    }
    ++clip.source_frames;
    if (index % options.skip != 0) return true;
    cv::Mat bgr = frame;
    if (frame.channels() == 1) cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
    if (frame.channels() == 4) cv::cvtColor(frame, bgr, cv::COLOR_BGRA2BGR);
    clip.frames.push_back(options.width > 0 ? compress_frame(bgr, options.width, options.height)
                                            : bgr.clone());
    return options.max_frames <= 0 || static_cast<int>(clip.frames.size()) < options.max_frames;
  }
};

// FFmpeg on a video file; DataError naming the file and what is wrong with it.
cv::VideoCapture open_video_file(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path) && fs::file_size(path, ec) == 0 && !ec) {
    throw DataError(path.string() + ": empty file (0 bytes), not a video");
  }
  cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
  if (!capture.isOpened()) {
    throw DataError(path.string() +
                    ": cannot open video (not a video file, or one cut off "
                    "before its index)");
  }
  return capture;
}

}  // namespace

std::vector<fs::path> frame_files(const fs::path& folder) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.is_regular_file() && is_image(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

cv::Mat compress_frame(const cv::Mat& frame, int width, int height) {
  if (frame.cols == width && frame.rows == height) return frame.clone();
  cv::Mat out;
  cv::resize(frame, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return out;
}

VideoClip read_video(const fs::path& path, const VideoReadOptions& options) {
  check_options(path, options);
  if (!fs::exists(path)) throw DataError(path.string() + ": video not found");
  VideoClip clip;
  FrameSink sink{path, options, clip, {}};

  if (is_recording(path)) {
    const RecordedFrames bag = read_recording(path, options.topic);
    for (std::size_t i = 0; i < bag.frames.size(); ++i) {
      if (!sink.push(bag.frames[i], static_cast<int>(i))) break;
    }
    const double fps = options.fps > 0
                           ? options.fps
                           : fps_from_stamps(bag.stamps_ns, path.string() + " " + bag.topic);
    clip.fps = fps / options.skip;
    return clip;
  }
  if (fs::is_directory(path)) {
    const auto files = frame_files(path);
    if (files.empty()) throw DataError(path.string() + ": folder holds no .png/.jpg frames");
    for (std::size_t i = 0; i < files.size(); ++i) {
      const cv::Mat frame =
          read_image(files[i], files[i].string() + ": frame " + std::to_string(i));
      if (!sink.push(frame, static_cast<int>(i))) break;
    }
    if (options.fps <= 0) {
      throw DataError(path.string() +
                      ": a frame folder has no frame rate; give fps in the manifest");
    }
    clip.fps = options.fps / options.skip;
    return clip;
  }

  cv::VideoCapture capture = open_video_file(path);
  const double container_fps = capture.get(cv::CAP_PROP_FPS);
  const int expected = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_COUNT));
  cv::Mat frame;
  int index = 0;
  bool more = true;
  while (more && capture.read(frame)) {
    more = sink.push(frame, index++);
  }
  if (clip.source_frames == 0) throw DataError(path.string() + ": video has zero readable frames");
  // A container that promises more frames than decode is truncated or corrupt. Allow a frame of
  // slack: some muxers count one frame more than they store.
  if (more && expected > 0 && clip.source_frames < expected - 1) {
    throw DataError(path.string() + ": truncated or corrupt: decoding stopped at frame " +
                    std::to_string(clip.source_frames) + " of " + std::to_string(expected));
  }
  const double fps = options.fps > 0 ? options.fps : container_fps;
  if (!(fps > 0)) throw DataError(path.string() + ": video has no frame rate");
  clip.fps = fps / options.skip;
  return clip;
}

VideoInfo probe_video(const fs::path& path, const std::string& topic) {
  if (!fs::exists(path)) throw DataError(path.string() + ": video not found");
  VideoInfo info;
  if (is_recording(path)) {
    const RecordedFrames bag = read_recording_stamps(path, topic);
    info.frames = static_cast<int>(bag.stamps_ns.size());
    info.fps = bag.stamps_ns.size() >= 2 ? fps_from_stamps(bag.stamps_ns, path.string()) : 0.0;
    return info;
  }
  if (fs::is_directory(path)) {
    const auto files = frame_files(path);
    if (files.empty()) throw DataError(path.string() + ": folder holds no .png/.jpg frames");
    const cv::Mat first = read_image(files.front(), files.front().string() + ": frame 0");
    info.frames = static_cast<int>(files.size());
    info.width = first.cols;
    info.height = first.rows;
    return info;
  }
  cv::VideoCapture capture = open_video_file(path);
  info.frames = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_COUNT));
  info.fps = capture.get(cv::CAP_PROP_FPS);
  info.width = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_WIDTH));
  info.height = static_cast<int>(capture.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (info.frames <= 0) throw DataError(path.string() + ": video has zero frames");
  return info;
}

void write_video(const fs::path& path, const std::vector<cv::Mat>& frames, double fps) {
  if (frames.empty()) throw RuntimeError(path.string() + ": no frames to write");
  if (!(fps > 0)) throw RuntimeError(path.string() + ": fps must be > 0");
  const cv::Size size = frames.front().size();
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);

  atomic_write_with(path, [&](const fs::path& tmp) {
    if (ext.empty()) {
      fs::create_directories(tmp);
      for (std::size_t i = 0; i < frames.size(); ++i) {
        char name[32];
        std::snprintf(name, sizeof(name), "%06zu.png", i);
        if (!cv::imwrite((tmp / name).string(), frames[i])) {
          throw RuntimeError(path.string() + ": cannot write frame " + std::to_string(i));
        }
      }
      return;
    }
    int fourcc = 0;
    if (ext == ".mp4") {
      fourcc = cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    } else if (ext == ".avi") {
      fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    } else {
      throw RuntimeError(path.string() + ": unsupported video extension '" + ext +
                         "' (use .mp4, .avi or a folder)");
    }
    cv::VideoWriter writer(tmp.string(), cv::CAP_FFMPEG, fourcc, fps, size, true);
    if (!writer.isOpened()) throw RuntimeError(path.string() + ": cannot open video writer");
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (frames[i].size() != size || frames[i].type() != CV_8UC3) {
        throw RuntimeError(path.string() + ": frame " + std::to_string(i) +
                           " differs in size or type from frame 0");
      }
      writer.write(frames[i]);
    }
    writer.release();
  });
}

}  // namespace wmfc

// Video input/output: mp4/avi through OpenCV's FFmpeg back end, folders of png/jpg frames, and
// the image topic of a robot recording: a ROS 1 bag or a ROS 2 bag in MCAP (core/recording.h).
// Frames are 8-bit BGR cv::Mat (OpenCV's convention); `frames_to_tensor` (tensor.h) converts.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace wmfc {

struct VideoReadOptions {
  int width = 0;  // resize ("compress") to width x height with INTER_AREA; 0 = keep
  int height = 0;
  int skip = 1;        // keep every `skip`-th frame (1 = all)
  int max_frames = 0;  // trim to at most this many kept frames; 0 = all
  double fps = 0.0;    // fps when the container has none (frame folders); 0 = from container
  std::string topic;   // ROS bags: the image topic; empty = the bag's only one
};

struct VideoClip {
  std::vector<cv::Mat> frames;  // BGR, CV_8UC3, all the same size
  double fps = 0.0;             // of the kept frames (container fps / skip)
  int source_frames = 0;        // frames decoded before skip/trim
};

// Reads a video file, a folder of .png/.jpg frames (sorted by name) or a recording's image topic
// (frames in message order; fps from the time stamps unless options.fps is given).
// Throws DataError naming the file (and frame index) when it is missing, unreadable, truncated,
// has zero frames or frames of changing size.
VideoClip read_video(const std::filesystem::path& path, const VideoReadOptions& options = {});

// The .png/.jpg frames of a frame folder, sorted by name (the order read_video uses).
std::vector<std::filesystem::path> frame_files(const std::filesystem::path& folder);

// Basic facts about a video without decoding every frame (frame folders: counts the files).
// What a video holds, without decoding it. A recording's (core/recording.h) comes from its
// topic's time stamps (`topic`: empty = its only image topic): frames and fps, width and height
// 0, its images not decoded.
struct VideoInfo {
  int frames = 0;
  double fps = 0.0;
  int width = 0;
  int height = 0;
};
VideoInfo probe_video(const std::filesystem::path& path, const std::string& topic = "");

// Writes frames as .mp4 (mp4v), .avi (MJPG) or, when `path` has no extension, a folder of PNGs.
// Atomic: written to a temporary name in the same folder and renamed when complete.
void write_video(const std::filesystem::path& path, const std::vector<cv::Mat>& frames, double fps);

// Resizes to width x height with INTER_AREA (the paper's "compression", e.g. 1200x700 → 256x144).
cv::Mat compress_frame(const cv::Mat& frame, int width, int height);

}  // namespace wmfc

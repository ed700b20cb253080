#include "core/video.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/tensor.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

// Smooth frames with a moving square: compress well, so codec error stays small.
std::vector<cv::Mat> make_frames(int count, int width = 160, int height = 96) {
  std::vector<cv::Mat> frames;
  for (int t = 0; t < count; ++t) {
    cv::Mat f(height, width, CV_8UC3);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        f.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(x * 255 / width),
                                          static_cast<uchar>(y * 255 / height), 128);
      }
    }
    cv::rectangle(f, cv::Rect(10 + 4 * t, 30, 24, 24), cv::Scalar(20, 40, 240), cv::FILLED);
    frames.push_back(f);
  }
  return frames;
}

double psnr(const cv::Mat& a, const cv::Mat& b) {
  return cv::PSNR(a, b);
}

}  // namespace

TEST(Video, Mp4RoundTripWithinCodecTolerance) {
  TempDir dir;
  const auto frames = make_frames(12);
  const auto file = dir.path / "clip.mp4";
  wmfc::write_video(file, frames, 10.0);
  const auto clip = wmfc::read_video(file);
  ASSERT_EQ(clip.frames.size(), frames.size());
  EXPECT_DOUBLE_EQ(clip.fps, 10.0);
  for (std::size_t i = 0; i < frames.size(); ++i)
    EXPECT_GT(psnr(frames[i], clip.frames[i]), 28.0) << i;
  const auto info = wmfc::probe_video(file);
  EXPECT_EQ(info.frames, 12);
  EXPECT_EQ(info.width, 160);
  EXPECT_EQ(info.height, 96);
}

TEST(Video, FrameFolderRoundTripIsLossless) {
  TempDir dir;
  const auto frames = make_frames(5);
  const auto folder = dir.path / "frames";
  wmfc::write_video(folder, frames, 10.0);
  wmfc::VideoReadOptions options;
  options.fps = 5.0;
  const auto clip = wmfc::read_video(folder, options);
  ASSERT_EQ(clip.frames.size(), 5u);
  EXPECT_DOUBLE_EQ(clip.fps, 5.0);
  for (std::size_t i = 0; i < frames.size(); ++i)
    EXPECT_EQ(cv::norm(frames[i], clip.frames[i]), 0.0);
}

TEST(Video, FrameFolderNeedsFps) {
  TempDir dir;
  wmfc::write_video(dir.path / "frames", make_frames(2), 10.0);
  EXPECT_EQ(error_of([&] { wmfc::read_video(dir.path / "frames"); }),
            (dir.path / "frames").string() +
                ": a frame folder has no frame rate; give fps in the manifest");
}

TEST(Video, ResizeSkipAndTrim) {
  TempDir dir;
  const auto folder = dir.path / "frames";
  const auto frames = make_frames(10);
  wmfc::write_video(folder, frames, 10.0);
  wmfc::VideoReadOptions options;
  options.fps = 10.0;
  options.width = 80;
  options.height = 48;
  options.skip = 3;
  options.max_frames = 3;
  const auto clip = wmfc::read_video(folder, options);
  ASSERT_EQ(clip.frames.size(), 3u);  // frames 0, 3, 6 (9 trimmed away)
  EXPECT_EQ(clip.frames[0].cols, 80);
  EXPECT_EQ(clip.frames[0].rows, 48);
  EXPECT_NEAR(clip.fps, 10.0 / 3.0, 1e-12);
  cv::Mat expected;
  cv::resize(frames[6], expected, cv::Size(80, 48), 0, 0, cv::INTER_AREA);
  EXPECT_EQ(cv::norm(expected, clip.frames[2]), 0.0);
}

TEST(Video, TensorConversionRangeAndRoundTrip) {
  const auto frames = make_frames(3, 32, 16);
  const auto t = wmfc::frames_to_tensor(frames);
  ASSERT_EQ(t.sizes(), (std::vector<std::int64_t>{3, 3, 16, 32}));
  EXPECT_GE(t.min().item<float>(), -1.0f);
  EXPECT_LE(t.max().item<float>(), 1.0f);
  // Pixel (0,0) is BGR (0,0,128): the tensor is RGB.
  EXPECT_NEAR(t[0][0][0][0].item<float>(), 128 / 127.5 - 1, 1e-6);
  EXPECT_NEAR(t[0][2][0][0].item<float>(), -1.0, 1e-6);
  const auto back = wmfc::tensor_to_frames(t);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(cv::norm(frames[i], back[i]), 0.0);
}

TEST(Video, MissingFileIsDataError) {
  EXPECT_EQ(error_of([] { wmfc::read_video("/no/such/video.mp4"); }),
            "/no/such/video.mp4: video not found");
}

TEST(Video, NonVideoFileIsDataError) {
  TempDir dir;
  const auto file = dir.write("notes.mp4", "this is not a video at all");
  EXPECT_EQ(
      error_of([&] { wmfc::read_video(file); }),
      file.string() + ": cannot open video (not a video file, or one cut off before its index)");
  EXPECT_EQ(
      error_of([&] { wmfc::probe_video(file); }),
      file.string() + ": cannot open video (not a video file, or one cut off before its index)");
  const auto empty = dir.write("empty.mp4", "");
  EXPECT_EQ(error_of([&] { wmfc::read_video(empty); }),
            empty.string() + ": empty file (0 bytes), not a video");
  EXPECT_EQ(error_of([&] { wmfc::probe_video(empty); }),
            empty.string() + ": empty file (0 bytes), not a video");
}

TEST(Video, TruncatedVideoIsDataErrorNamingTheFile) {
  TempDir dir;
  for (const char* name : {"clip.avi", "clip.mp4"}) {
    const auto file = dir.path / name;
    wmfc::write_video(file, make_frames(20), 10.0);
    fs::resize_file(file, fs::file_size(file) / 2);
    const std::string message = error_of([&] { wmfc::read_video(file); });
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
  }
  // An avi keeps its index up front: decoding stops early and the frame is named.
  const auto avi = dir.path / "clip.avi";
  EXPECT_NE(error_of([&] { wmfc::read_video(avi); }).find("truncated or corrupt"),
            std::string::npos);
}

TEST(Video, EmptyFolderIsDataError) {
  TempDir dir;
  fs::create_directories(dir.path / "empty");
  EXPECT_EQ(error_of([&] { wmfc::read_video(dir.path / "empty"); }),
            (dir.path / "empty").string() + ": folder holds no .png/.jpg frames");
}

TEST(Video, CorruptFrameInFolderNamesFrame) {
  TempDir dir;
  wmfc::write_video(dir.path / "frames", make_frames(3), 10.0);
  const auto bad = dir.write("frames/000001.png", "garbage");
  wmfc::VideoReadOptions options;
  options.fps = 10;
  EXPECT_EQ(error_of([&] { wmfc::read_video(dir.path / "frames", options); }),
            bad.string() + ": frame 1: not a JPEG or PNG image");
}

// The frame folder of a new user (docs/reliability.md §5): the third JPEG cut at 500 bytes was
// decoded by OpenCV into a grey remainder; it is now a DataError naming it, as is a frame too
// small to hold a dial, in a folder or a video file.
TEST(Video, TornJpegAndTinyFramesAreDataErrors) {
  TempDir dir;
  const auto frames = make_frames(4);
  std::vector<uchar> jpeg;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_TRUE(cv::imencode(".jpg", frames[i], jpeg));
    const std::string bytes(jpeg.begin(), jpeg.end());
    dir.write("jpegs/00000" + std::to_string(i) + ".jpg", i == 2 ? bytes.substr(0, 500) : bytes);
  }
  wmfc::VideoReadOptions options;
  options.fps = 10;
  EXPECT_EQ(error_of([&] { wmfc::read_video(dir.path / "jpegs", options); }),
            (dir.path / "jpegs/000002.jpg").string() +
                ": frame 2: torn JPEG: the data ends inside a segment, before its image data (500 "
                "bytes; the file was cut off)");
  wmfc::write_video(dir.path / "tiny", make_frames(3, 12, 40), 10.0);
  EXPECT_EQ(error_of([&] { wmfc::read_video(dir.path / "tiny", options); }),
            (dir.path / "tiny/000000.png").string() +
                ": frame 0 is 12x40: a frame smaller than 16x16 pixels cannot show a gauge's dial");
  wmfc::write_video(dir.path / "tiny.avi", make_frames(3, 48, 8), 10.0);
  EXPECT_EQ(error_of([&] { wmfc::read_video(dir.path / "tiny.avi"); }),
            (dir.path / "tiny.avi").string() +
                ": frame 0 is 48x8: a frame smaller than 16x16 pixels cannot show a gauge's dial");
}

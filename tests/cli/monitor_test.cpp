// `wmfc monitor` end to end on a tiny untrained detector (tests/pipeline/live_fixture.h): the
// decision and detection frame of the offline (`wmfc eval`) path, stdin raw frames,
// --until-decision, each action, errors, SIGINT.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>

#include "pipeline/frame_source.h"
#include "tests/cli/spawn.h"
#include "tests/pipeline/live_fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::test::fixture_frames;
using wmfc::test::json_lines;
using wmfc::test::LiveFixture;
using wmfc::test::read_file;
using wmfc::test::shell_output;
using wmfc::test::wait_until;
using wmfc::test::without_latency;
using wmfc::test::write_png_frames;

namespace {

class Monitor : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fixture_ = new LiveFixture();
    const fs::path& dir = fixture_->dir;
    video_ = dir / "inspection.avi";
    wmfc::write_video(video_, fixture_frames(12), 10.0);
    // What the binary will decode: the same FFmpeg decoder, no resize.
    decoded_ = new std::vector<cv::Mat>(wmfc::read_video(video_).frames);
    raw_ = dir / "inspection.bgr24";
    std::ofstream raw(raw_, std::ios::binary);
    for (const cv::Mat& f : *decoded_)
      raw.write(reinterpret_cast<const char*>(f.data), static_cast<std::streamsize>(f.total() * 3));
  }
  static void TearDownTestSuite() {
    delete decoded_;
    delete fixture_;
  }

  // stdout of `wmfc monitor <arguments>`; the exit code in `code`, stderr in `err`.
  static std::string monitor(const std::string& arguments, int* code = nullptr,
                             std::string* err = nullptr) {
    const fs::path err_file = fixture_->dir / "monitor.err";
    const std::string out = shell_output(
        std::string(WMFC_BINARY) + " monitor " + arguments + " 2>" + err_file.string(), code);
    if (err) *err = read_file(err_file);
    return out;
  }

  // The lines of `recording` (written by `writer`, from the decoded frames of the video as PNG
  // files: OpenCV's writer, lossless) equal those of the video.
  static void expect_lines_of_the_video(const fs::path& recording, const std::string& writer) {
    const fs::path bands =
        fixture_->write_bands(recording.filename().string() + ".json", 1e-3, 1e9);
    const fs::path frames = fixture_->dir / (recording.filename().string() + "_frames");
    write_png_frames(*decoded_, frames);
    int code = -1;
    std::string err;
    shell_output(writer + " " + recording.string() + " --from-frames " + frames.string() +
                     " --topic /ptz/image/compressed",
                 &code);
    ASSERT_EQ(code, 0) << writer;
    const auto from_file = json_lines(
        monitor("--bands " + bands.string() + " --source " + video_.string(), &code, &err));
    ASSERT_EQ(code, 0) << err;
    const auto from_recording = json_lines(
        monitor("--bands " + bands.string() + " --source " + recording.string(), &code, &err));
    ASSERT_EQ(code, 0) << err;
    ASSERT_EQ(from_recording.size(), 12u) << err;
    EXPECT_EQ(without_latency(from_recording), without_latency(from_file));
  }

  static LiveFixture* fixture_;
  static fs::path video_, raw_;
  static std::vector<cv::Mat>* decoded_;
};

LiveFixture* Monitor::fixture_ = nullptr;
fs::path Monitor::video_;
fs::path Monitor::raw_;
std::vector<cv::Mat>* Monitor::decoded_ = nullptr;

TEST_F(Monitor, VideoFileReachesTheOfflineDecisionAtTheSameFrame) {
  const auto midway = fixture_->write_midway_bands("mid.json", *decoded_);
  const std::vector<double>& s = midway.success;
  const std::vector<double>& f = midway.failure;
  ASSERT_EQ(s.size(), 11u);
  const fs::path& bands = midway.file;
  const wmfc::VideoDecision& expected = midway.expected;
  ASSERT_TRUE(expected.detection.fired());

  int code = -1;
  std::string err;
  const auto lines = json_lines(
      monitor("--bands " + bands.string() + " --source " + video_.string(), &code, &err));
  ASSERT_EQ(code, 0) << err;
  ASSERT_EQ(lines.size(), 12u) << err;
  for (std::size_t t = 0; t < 11; ++t) {
    const json& j = lines[t];
    EXPECT_EQ(j.at("event"), "pair");
    EXPECT_EQ(j.at("pair"), t);
    EXPECT_EQ(j.at("frame"), t + 1);
    EXPECT_NEAR(j.at("time_s").get<double>(), 0.1 * static_cast<double>(t + 1), 1e-12);
    EXPECT_NEAR(j.at("score_success").get<double>(), s[t], 1e-5 * (1 + s[t]));
    EXPECT_NEAR(j.at("score_failure").get<double>(), f[t], 1e-5 * (1 + f[t]));
    const bool decided = static_cast<std::int64_t>(t) >= expected.detection.pair;
    EXPECT_EQ(j.at("state") == "pending", !decided) << j;
    EXPECT_EQ(j.at("action").is_null(), !decided) << j;
    EXPECT_GE(j.at("latency_ms").get<double>(), 0.0);
  }
  const json& final = lines.back();
  EXPECT_EQ(final.at("event"), "final");
  EXPECT_EQ(final.at("decision"), wmfc::to_string(expected.at_end));
  EXPECT_EQ(final.at("action"), wmfc::to_string(wmfc::action_for(expected.at_end)));
  EXPECT_EQ(final.at("decision_at_detection"), wmfc::to_string(expected.at_detection));
  EXPECT_EQ(final.at("detection").at("frame"), expected.detection.frame);
  EXPECT_EQ(final.at("detection").at("pair"), expected.detection.pair);
  EXPECT_EQ(final.at("undecided"), expected.undecided);
  EXPECT_EQ(final.at("frames"), 12);
  EXPECT_EQ(final.at("pairs"), 11);
  // A success reports the gauge reading of the last frame; nothing else does.
  EXPECT_EQ(final.at("reading").is_null(), final.at("decision") != "success");
  if (!final.at("reading").is_null()) {
    EXPECT_TRUE(final.at("reading").contains("readable"));
  }
  EXPECT_DOUBLE_EQ(final.at("eta_success").get<double>(),
                   expected.classes[wmfc::VideoClass::kSuccess].eta.eta);
  EXPECT_DOUBLE_EQ(final.at("p_success").get<double>(),
                   expected.classes[wmfc::VideoClass::kSuccess].p);
  // The latency summary on stderr.
  EXPECT_NE(err.find("latency frame arrival -> decision line: p50"), std::string::npos) << err;
  EXPECT_NE(err.find("p99"), std::string::npos) << err;
}

TEST_F(Monitor, RawFramesOnStdinGiveTheLinesOfTheVideoFile) {
  const fs::path bands = fixture_->write_bands("stdin.json", 1e-3, 1e9);
  int code = -1;
  std::string err;
  const auto from_file = json_lines(
      monitor("--bands " + bands.string() + " --source " + video_.string(), &code, &err));
  ASSERT_EQ(code, 0) << err;
  const auto from_stdin = json_lines(monitor(
      "--bands " + bands.string() + " --source - --raw-size 96x48 --fps 10 < " + raw_.string(),
      &code, &err));
  ASSERT_EQ(code, 0) << err;
  ASSERT_EQ(from_stdin.size(), 12u);
  EXPECT_EQ(without_latency(from_stdin), without_latency(from_file));
}

// A ROS 1 bag written by Debian's python3-rosbag (tests/core/write_ros_bag.py), 10 fps in its
// stamps: the lines of the video.
TEST_F(Monitor, RosBagGivesTheLinesOfTheVideoFile) {
  expect_lines_of_the_video(
      fixture_->dir / "inspection.bag",
      "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) + "/tests/core/write_ros_bag.py");
}

// A ROS 2 bag in MCAP written by @mcap/core (tests/core/mcap_writer/write_mcap.mjs), zstd
// chunks, 10 fps in its stamps: the lines of the video.
TEST_F(Monitor, McapGivesTheLinesOfTheVideoFile) {
  expect_lines_of_the_video(
      fixture_->dir / "inspection.mcap",
      "node " + std::string(WMFC_SOURCE_DIR) + "/tests/core/mcap_writer/write_mcap.mjs");
}

TEST_F(Monitor, UntilDecisionStopsAtTheFirstDecidingPair) {
  // η_s below every score, η_f above: the success model flags the first pair → known failure.
  const fs::path bands = fixture_->write_bands("fail.json", 0.0, 1e9);
  int code = -1;
  const auto lines = json_lines(monitor(
      "--bands " + bands.string() + " --source " + video_.string() + " --until-decision", &code));
  ASSERT_EQ(code, 0);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].at("state"), "failure");
  EXPECT_EQ(lines[0].at("action"), "revisit_later");
  EXPECT_EQ(lines[1].at("event"), "final");
  EXPECT_EQ(lines[1].at("frames"), 2);
  EXPECT_EQ(lines[1].at("decision"), "failure");
  EXPECT_EQ(lines[1].at("detection").at("frame"), 1);
}

TEST_F(Monitor, EachClassEndsWithItsAction) {
  struct Case {
    double eta_s, eta_f;
    const char* decision;
    const char* action;
    bool undecided;
  };
  for (const Case& c : {Case{1e9, 0.0, "success", "proceed", false},
                        Case{0.0, 1e9, "failure", "revisit_later", false},
                        Case{0.0, 0.0, "ood", "zoom_and_retry", false},
                        Case{1e9, 1e9, "success", "proceed", true}}) {
    const fs::path bands =
        fixture_->write_bands(std::string(c.decision) + ".json", c.eta_s, c.eta_f);
    int code = -1;
    const auto lines =
        json_lines(monitor("--bands " + bands.string() + " --source " + video_.string(), &code));
    ASSERT_EQ(code, 0) << c.decision;
    ASSERT_FALSE(lines.empty());
    EXPECT_EQ(lines.back().at("decision"), c.decision);
    EXPECT_EQ(lines.back().at("action"), c.action);
    EXPECT_EQ(lines.back().at("undecided"), c.undecided);
    // The (0,0) case stays pending on every pair and is resolved only at the end.
    EXPECT_EQ(lines.front().at("state"), c.undecided ? "pending" : c.decision);
    if (c.undecided) {
      EXPECT_TRUE(lines.back().at("detection").is_null());
    }
  }
}

// Found by fuzz_raw_frames (fuzz/regressions/fuzz_raw_frames): --raw-size 99999999x99999999
// asked for one frame of 3e16 bytes before reading it.
TEST(RawFrames, OversizedRawSizeIsRefusedBeforeAnyAllocation) {
  using wmfc::parse_raw_size;
  using wmfc::test::error_of;
  EXPECT_EQ(error_of([] { parse_raw_size("99999999x99999999", "--raw-size"); }),
            "--raw-size: at most 16384 pixels a side and 67108864 pixels a frame, got "
            "'99999999x99999999'");
  EXPECT_EQ(error_of([] { parse_raw_size("16384x8192", "--raw-size"); }),
            "--raw-size: at most 16384 pixels a side and 67108864 pixels a frame, got "
            "'16384x8192'");
  const auto raw = parse_raw_size("7680x4320", "--raw-size");
  EXPECT_EQ(raw.width, 7680);
  EXPECT_EQ(raw.height, 4320);
}

TEST_F(Monitor, ReportsBadSourcesAndOptions) {
  const fs::path bands = fixture_->write_bands("errors.json", 1.0, 1.0);
  int code = -1;
  std::string err;
  monitor("--bands " + bands.string() + " --source /nonexistent/video.mp4", &code, &err);
  EXPECT_EQ(code, 3);
  EXPECT_NE(err.find("/nonexistent/video.mp4: no such video, frame folder or device"),
            std::string::npos)
      << err;
  monitor("--bands " + bands.string() + " --source - < " + raw_.string(), &code, &err);
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("need --raw-size WIDTHxHEIGHT"), std::string::npos) << err;
  monitor("--bands " + bands.string() + " --source - --raw-size 96x48 < " + raw_.string(), &code,
          &err);
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("stdin: the source reports no frame rate; give --fps"), std::string::npos)
      << err;
  // 100 bytes are not a 96x48 frame.
  const fs::path truncated = fixture_->tmp.write("truncated.bgr24", read_file(raw_).substr(0, 100));
  monitor(
      "--bands " + bands.string() + " --source - --raw-size 96x48 --fps 10 < " + truncated.string(),
      &code, &err);
  EXPECT_EQ(code, 3);
  EXPECT_NE(err.find("stdin: the stream ended inside frame 0 (100 of 13824 bytes"),
            std::string::npos)
      << err;
  monitor("--bands " + bands.string() + " --metric latent_std --source " + video_.string(), &code,
          &err);
  EXPECT_EQ(code, 3);
  EXPECT_NE(err.find("no success band for metric 'latent_std'"), std::string::npos) << err;
}

// Bands whose experiment names a combination as its detector are decided by it: each pair line
// holds the combination's evidence and every metric's own score; --detector picks another.
TEST_F(Monitor, DecidesTheDetectorTheBandsNameACombinationOfScores) {
  const std::string key = "bonferroni(latent_pred_error+latent_std)";
  // Thresholds above every score: nothing fires and the (0,0) rule decides.
  const fs::path bands = fixture_->write_combination_bands("combination.json", key, 1e9, 1e9);
  int code = -1;
  std::string err;
  const auto lines = json_lines(
      monitor("--bands " + bands.string() + " --source " + video_.string(), &code, &err));
  ASSERT_EQ(code, 0) << err;
  ASSERT_EQ(lines.size(), 12u);  // 11 pairs and the final line
  const auto [success, failure] = fixture_->offline_scores(*decoded_);
  ASSERT_EQ(success.size(), 11u);
  for (std::size_t t = 0; t < 11; ++t) {
    const json& pair = lines[t];
    const double s = pair.at("scores").at("latent_pred_error").at("success");
    const double f = pair.at("scores").at("latent_pred_error").at("failure");
    EXPECT_NEAR(s, success[t], 1e-5 * (1 + success[t])) << t;
    EXPECT_NEAR(f, failure[t], 1e-5 * (1 + failure[t])) << t;
    // latent_std does not depend on the model.
    EXPECT_EQ(pair.at("scores").at("latent_std").at("success"),
              pair.at("scores").at("latent_std").at("failure"));
    // Every score below the nine calibration maxima: p = 1 for both metrics, evidence 0.
    EXPECT_EQ(pair.at("score_success"), 0.0) << t;
    EXPECT_FALSE(pair.contains("min_success"));
  }
  const json& final = lines.back();
  EXPECT_EQ(final.at("metric"), key);
  EXPECT_EQ(final.at("undecided"), true);
  EXPECT_EQ(final.at("p_success"), 1.0);
  // Nine calibration videos: Bonferroni's smallest p-value, 2/10, is above the level 1/10.
  EXPECT_NE(err.find(key + " at q = 0.9: its success detector can never fire"), std::string::npos)
      << err;

  const auto single = json_lines(monitor(
      "--bands " + bands.string() + " --detector latent_pred_error --source " + video_.string(),
      &code, &err));
  ASSERT_EQ(code, 0) << err;
  EXPECT_EQ(single.back().at("metric"), "latent_pred_error");
  EXPECT_FALSE(single.front().contains("scores"));
  EXPECT_NEAR(single.front().at("score_success").get<double>(), success[0],
              1e-5 * (1 + success[0]));

  monitor("--bands " + bands.string() + " --detector 'bonferroni(latent_pred_error+reader)' " +
              "--source " + video_.string(),
          &code, &err);
  EXPECT_EQ(code, 3);
  EXPECT_NE(err.find("no success band for metric 'reader'"), std::string::npos) << err;
  monitor("--bands " + bands.string() + " --detector 'fisher(latent_pred_error+latent_std)' " +
              "--source " + video_.string(),
          &code, &err);
  EXPECT_NE(code, 0);
  EXPECT_NE(err.find("fisher(latent_pred_error+latent_std)"), std::string::npos) << err;
}

TEST_F(Monitor, SigintEndsTheStreamWithTheFinalLine) {
  const fs::path bands = fixture_->write_bands("sigint.json", 1e9, 1e9);
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const fs::path out = fixture_->dir / "sigint.out";
  const wmfc::test::Child child = wmfc::test::spawn_wmfc(
      {"monitor", "--bands", bands.string(), "--source", "-", "--raw-size", "96x48", "--fps", "10"},
      pipe_fds[0], out, fixture_->dir / "sigint.err");
  ::close(pipe_fds[0]);
  // Three frames, then the camera keeps the stream open without sending more.
  const std::string raw = read_file(raw_);
  const std::size_t frame_bytes = 96 * 48 * 3;
  ASSERT_EQ(::write(pipe_fds[1], raw.data(), 3 * frame_bytes),
            static_cast<ssize_t>(3 * frame_bytes));
  ASSERT_TRUE(wait_until([&] { return json_lines(read_file(out)).size() == 2; }, 30))
      << read_file(fixture_->dir / "sigint.err");
  ::kill(child.pid, SIGINT);
  const int code = wmfc::test::wait_exit(child, 10);
  ::close(pipe_fds[1]);
  EXPECT_EQ(code, 0) << read_file(fixture_->dir / "sigint.err");
  const auto lines = json_lines(read_file(out));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines.back().at("event"), "final");
  EXPECT_EQ(lines.back().at("frames"), 3);
  EXPECT_EQ(lines.back().at("undecided"), true);
  EXPECT_NE(read_file(fixture_->dir / "sigint.err").find("interrupted"), std::string::npos);
}

// A stream that stops sending without closing: after --frame-timeout of silence monitor stops
// with one line naming the stall (exit 3); the pair lines of the frames that came stay written.
TEST_F(Monitor, StalledStdinStopsAfterTheFrameTimeout) {
  const fs::path bands = fixture_->write_bands("stall.json", 1e9, 1e9);
  const std::string raw = read_file(raw_);
  const std::size_t frame_bytes = 96 * 48 * 3;
  for (const std::size_t bytes : {3 * frame_bytes, 3 * frame_bytes + frame_bytes / 2}) {
    int pipe_fds[2];
    ASSERT_EQ(::pipe(pipe_fds), 0);
    const fs::path out = fixture_->dir / "stall.out", err = fixture_->dir / "stall.err";
    const auto start = std::chrono::steady_clock::now();
    const wmfc::test::Child child =
        wmfc::test::spawn_wmfc({"monitor", "--bands", bands.string(), "--source", "-", "--raw-size",
                                "96x48", "--fps", "10", "--frame-timeout", "1"},
                               pipe_fds[0], out, err);
    ::close(pipe_fds[0]);
    ASSERT_EQ(::write(pipe_fds[1], raw.data(), bytes), static_cast<ssize_t>(bytes));
    const int code = wmfc::test::wait_exit(child, 30);
    const double took =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ::close(pipe_fds[1]);
    EXPECT_EQ(code, 3) << read_file(err);
    const std::string expected =
        bytes == 3 * frame_bytes
            ? "wmfc: error: stdin: the stream stalled: no bytes for 1 s (--frame-timeout) after 3 "
              "frames\n"
            : "wmfc: error: stdin: the stream stalled: no bytes for 1 s (--frame-timeout) inside "
              "frame 3 (6912 of 13824 bytes)\n";
    const std::string message = read_file(err);
    ASSERT_GE(message.size(), expected.size()) << message;
    EXPECT_EQ(message.substr(message.size() - expected.size()), expected) << message;
    EXPECT_EQ(json_lines(read_file(out)).size(), 2u);
    EXPECT_LT(took, 20.0);
  }
}

// A frame of another size mid-stream ends the inspection with one line naming the frame.
TEST_F(Monitor, ResolutionChangeMidStreamStopsWithTheFrameNamed) {
  const fs::path bands = fixture_->write_bands("resize.json", 1e9, 1e9);
  const fs::path folder = fixture_->dir / "resized";
  fs::create_directories(folder);
  const auto large = fixture_frames(3), small = fixture_frames(2, 64, 32);
  for (int i = 0; i < 5; ++i) {
    cv::imwrite(
        (folder / fmt::format("f{:02d}.png", i)).string(),
        i < 3 ? large[static_cast<std::size_t>(i)] : small[static_cast<std::size_t>(i - 3)]);
  }
  int code = -1;
  std::string err;
  const std::string out = monitor(
      "--bands " + bands.string() + " --source " + folder.string() + " --fps 10", &code, &err);
  EXPECT_EQ(code, 3);
  EXPECT_NE(err.find("wmfc: error: " + folder.string() +
                     ": frame 3 is 64x32, but the stream began with 96x48 frames; one inspection "
                     "has one resolution\n"),
            std::string::npos)
      << err;
  EXPECT_EQ(json_lines(out).size(), 2u);
}

// Timestamps that repeat (each twice, as a stream that resends frames) are not read: every frame
// is classified in order at --fps, as the frames of a clean video.
TEST_F(Monitor, RepeatedTimestampsAreClassifiedInFrameOrder) {
  int code = -1;
  shell_output("command -v ffmpeg >/dev/null", &code);
  if (code != 0) GTEST_SKIP() << "no ffmpeg to make the video";
  const fs::path dir = fixture_->dir;
  const std::string clean = (dir / "clean.mkv").string(),
                    repeated = (dir / "repeated.mkv").string();
  shell_output("ffmpeg -v error -y -f lavfi -i testsrc=size=96x48:rate=10 -frames:v 8 -c:v mpeg4 " +
                   clean + " && ffmpeg -v error -y -i " + clean +
                   " -c copy -bsf:v 'setts=pts=floor(N/2)*100:dts=floor(N/2)*100' " + repeated,
               &code);
  ASSERT_EQ(code, 0);
  ASSERT_NE(shell_output("ffprobe -v error -show_entries packet=pts_time -of csv " + repeated)
                .find("packet,0.000000\npacket,0.000000\n"),
            std::string::npos);
  const fs::path bands = fixture_->write_bands("repeated.json", 1e9, 1e9);
  std::string err;
  const auto a = without_latency(json_lines(
      monitor("--bands " + bands.string() + " --source " + repeated + " --fps 10", &code, &err)));
  EXPECT_EQ(code, 0) << err;
  const auto b = without_latency(
      json_lines(monitor("--bands " + bands.string() + " --source " + clean + " --fps 10")));
  ASSERT_EQ(a.size(), 8u);
  EXPECT_EQ(a.back().at("frames"), 8);
  EXPECT_EQ(a, b);
}

}  // namespace

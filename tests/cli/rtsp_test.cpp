// `wmfc monitor --source rtsp://…` against a real RTSP server: GStreamer's
// (tests/cli/rtsp_server.py, Debian's gir1.2-gst-rtsp-server-1.0 under /usr/bin/python3) serving an
// MJPEG video of the tiny detector's frames (tests/pipeline/live_fixture.h) at 20 fps on a free
// loopback port. The JPEGs travel unchanged as RTP/JPEG, so monitor decodes the same JPEG data from
// the stream as from the file and the lines are equal, score for score. Then the server is killed
// mid-stream and restarted (one gap line, fresh pairs whose scores are the file's), killed for
// good or stopped (exit 3 within --frame-timeout).
#include <gtest/gtest.h>

#include <signal.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <optional>
#include <regex>
#include <thread>

#include "core/video.h"
#include "tests/cli/spawn.h"
#include "tests/pipeline/live_fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::test::json_lines;
using wmfc::test::LiveFixture;
using wmfc::test::read_file;
using wmfc::test::wait_until;

namespace {

constexpr int kFrames = 40;  // 2 s at 20 fps
const char* const kServer = WMFC_SOURCE_DIR "/tests/cli/rtsp_server.py";

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The test's RTSP server process; killed when it goes out of scope.
class RtspServer {
 public:
  // Serves `video` on `port` (0: a free one); fails the test when it does not listen within 20 s.
  RtspServer(const fs::path& video, int port, const fs::path& dir) {
    out_ = dir / "server.out";
    fs::remove(out_);  // the port line of an earlier server
    child_ = wmfc::test::spawn(
        {"/usr/bin/python3", kServer, "serve", video.string(), "--port", std::to_string(port)}, -1,
        out_, dir / "server.err");
    std::smatch m;
    wait_until(
        [&] {
          const std::string text = read_file(out_);
          if (!std::regex_search(text, m, std::regex("port (\\d+)\n"))) return false;
          port_ = std::stoi(m[1]);
          return true;
        },
        20);
    EXPECT_GT(port_, 0) << read_file(dir / "server.err");
  }
  ~RtspServer() { kill(); }
  void kill() {
    if (child_.pid <= 0) return;
    ::kill(child_.pid, SIGKILL);
    wmfc::test::wait_exit(child_, 10);
    child_.pid = -1;
  }
  void signal(int number) const { ::kill(child_.pid, number); }
  std::string url() const { return "rtsp://127.0.0.1:" + std::to_string(port_) + "/inspection"; }
  int port() const { return port_; }

 private:
  wmfc::test::Child child_;
  fs::path out_;
  int port_ = 0;
};

class Rtsp : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fixture_ = new LiveFixture();
    const fs::path& dir = fixture_->dir;
    const fs::path jpegs = dir / "jpeg";
    fs::create_directories(jpegs);
    const std::vector<cv::Mat> frames = wmfc::test::fixture_frames(kFrames);
    for (int i = 0; i < kFrames; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%04d.jpg", i);
      cv::imwrite((jpegs / name).string(), frames[static_cast<std::size_t>(i)]);
    }
    video_ = dir / "inspection.avi";
    int code = -1;
    wmfc::test::shell_output("/usr/bin/python3 " + std::string(kServer) + " mux " + jpegs.string() +
                                 " " + video_.string() + " --fps 20",
                             &code);
    ASSERT_EQ(code, 0) << "the RTSP server's packages are missing (scripts/install_deps.sh "
                          "installs gir1.2-gst-rtsp-server-1.0 and GStreamer's plugins)";
    // η_s midway between two of the file's success scores (live and offline scores agree to
    // ~1e-7, not bit for bit), η_f above all: the success model flags the video part-way.
    std::vector<double> success = fixture_->offline_scores(wmfc::read_video(video_).frames).first;
    std::sort(success.begin(), success.end());
    bands_ = fixture_->write_bands("rtsp.json", (success[33] + success[34]) / 2, 1e9);
    from_file_ = new std::vector<json>(monitor_lines(video_.string()));
  }
  static void TearDownTestSuite() {
    delete from_file_;
    delete fixture_;
  }

  // The lines of monitor on `source` run to its end (exit 0), without latency_ms.
  static std::vector<json> monitor_lines(const std::string& source) {
    int exit_code = -1;
    const fs::path err = fixture_->dir / "monitor.err";
    std::vector<json> lines = json_lines(wmfc::test::shell_output(
        std::string(WMFC_BINARY) + " monitor --bands " + bands_.string() + " --source " + source +
            " --frame-timeout 10 2>" + err.string(),
        &exit_code));
    EXPECT_EQ(exit_code, 0) << read_file(err);
    for (json& j : lines)
      j.erase("latency_ms");
    return lines;
  }

  // Starts monitor on `url` in the background, its stdout and stderr in monitor.out/.err.
  static wmfc::test::Child spawn_monitor(const std::string& url, const std::string& timeout) {
    fs::remove(fixture_->dir / "monitor.out");  // the lines of an earlier test's monitor
    return wmfc::test::spawn_wmfc(
        {"monitor", "--bands", bands_.string(), "--source", url, "--frame-timeout", timeout}, -1,
        fixture_->dir / "monitor.out", fixture_->dir / "monitor.err");
  }
  static std::vector<json> monitor_output() {
    return json_lines(read_file(fixture_->dir / "monitor.out"));
  }
  static std::string monitor_errors() { return read_file(fixture_->dir / "monitor.err"); }

  // Monitor on `url` with --frame-timeout 2; after 5 pair lines, `stop` the server: monitor must
  // exit 3 within the timeout (+2.5 s for a loaded machine; 0.2 s at most measured), its pair
  // lines written and no final line. Those lines.
  static std::vector<json> stop_mid_stream(const std::string& url,
                                           const std::function<void()>& stop) {
    const wmfc::test::Child monitor = spawn_monitor(url, "2");
    EXPECT_TRUE(wait_until([] { return monitor_output().size() >= 5; }, 30)) << monitor_errors();
    stop();
    const auto stopped = std::chrono::steady_clock::now();
    const int code = wmfc::test::wait_exit(monitor, 30);
    const double took = seconds_since(stopped);
    std::printf("stopped to exit: %.2f s\n", took);
    EXPECT_EQ(code, 3) << monitor_errors();
    EXPECT_LT(took, 2.0 + 2.5);
    const std::vector<json> lines = monitor_output();
    EXPECT_FALSE(lines.empty());
    for (const json& line : lines)
      EXPECT_EQ(line.at("event"), "pair");
    return lines;
  }

  // The tail of monitor's stderr matches `pattern`: "wmfc: error: <url>: <pattern>\n".
  static void expect_error(const std::string& url, const std::string& pattern) {
    const std::regex expected("wmfc: error: " + std::regex_replace(url, std::regex("[.]"), "[.]") +
                              ": " + pattern + "\n$");
    EXPECT_TRUE(std::regex_search(monitor_errors(), expected)) << monitor_errors();
  }

  static void expect_scores_of_file_pair(const json& line, std::size_t file_pair) {
    ASSERT_LT(file_pair + 1, from_file_->size());
    const json& expected = (*from_file_)[file_pair];
    EXPECT_EQ(line.at("score_success"), expected.at("score_success")) << line;
    EXPECT_EQ(line.at("score_failure"), expected.at("score_failure")) << line;
  }

  static LiveFixture* fixture_;
  static fs::path video_, bands_;
  static std::vector<json>* from_file_;  // monitor's lines on the video file
};

LiveFixture* Rtsp::fixture_ = nullptr;
fs::path Rtsp::video_;
fs::path Rtsp::bands_;
std::vector<json>* Rtsp::from_file_ = nullptr;

TEST_F(Rtsp, StreamGivesTheLinesOfTheVideoFile) {
  ASSERT_EQ(from_file_->size(), static_cast<std::size_t>(kFrames));
  RtspServer server(video_, 0, fixture_->dir);
  const std::vector<json> from_stream = monitor_lines(server.url());
  EXPECT_EQ(from_stream, *from_file_);
  EXPECT_EQ(from_file_->front().at("state"), "pending");
  EXPECT_EQ(from_file_->back().at("decision"), "failure");
}

// Killed after some pairs and restarted 0.5 s later on the same port: one gap line; the restarted
// server plays the video from its first frame, and the pairs after the gap are the file's pairs
// from the first (no pair spans the gap, no frame is torn); its end ends the inspection.
TEST_F(Rtsp, RestartedServerGivesOneGapLineAndFreshPairs) {
  std::optional<RtspServer> server(std::in_place, video_, 0, fixture_->dir);
  const int port = server->port();
  const wmfc::test::Child monitor = spawn_monitor(server->url(), "10");
  ASSERT_TRUE(wait_until([] { return monitor_output().size() >= 10; }, 30)) << monitor_errors();
  server.reset();
  const auto killed = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  server.emplace(video_, port, fixture_->dir);
  const double listening = seconds_since(killed);
  ASSERT_EQ(wmfc::test::wait_exit(monitor, 30), 0) << monitor_errors();
  const double took = seconds_since(killed);

  const std::vector<json> lines = monitor_output();
  std::vector<std::size_t> gaps;
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (lines[i].at("event") == "gap") gaps.push_back(i);
  ASSERT_EQ(gaps.size(), 1u) << monitor_errors();
  const std::size_t g = gaps[0];
  const json& gap = lines[g];
  const std::int64_t before = gap.at("frames");
  ASSERT_GE(before, 11);
  ASSERT_EQ(g, static_cast<std::size_t>(before - 1));  // the pairs of the frames before it
  const double seconds = gap.at("seconds"), down_s = gap.at("down_s");
  EXPECT_GT(down_s, 0.5);  // the server was down for longer
  EXPECT_LE(down_s, seconds);
  EXPECT_LT(seconds, took);
  EXPECT_EQ(gap.at("frames_lost"), static_cast<std::int64_t>(std::floor(down_s * 20)));
  EXPECT_GE(gap.at("reconnects"), 1);
  std::printf("gap: %s; server listening again %.3f s after the kill\n", gap.dump().c_str(),
              listening);

  ASSERT_EQ(lines.size(), g + 1 + (kFrames - 1) + 1);
  for (std::size_t t = 0; t < g; ++t) {
    EXPECT_EQ(lines[t].at("pair"), t);
    expect_scores_of_file_pair(lines[t], t);
  }
  for (std::size_t t = 0; t + 1 < kFrames; ++t) {
    const json& line = lines[g + 1 + t];
    EXPECT_EQ(line.at("event"), "pair");
    EXPECT_EQ(line.at("pair"), g + t);  // pair indices go on over the gap
    expect_scores_of_file_pair(line, t);
  }
  const json& final = lines.back();
  EXPECT_EQ(final.at("event"), "final");
  EXPECT_EQ(final.at("frames"), before + kFrames);
  EXPECT_EQ(final.at("pairs"), static_cast<std::int64_t>(g) + kFrames - 1);
  EXPECT_NE(monitor_errors().find("1 gap (the stream reconnected)"), std::string::npos)
      << monitor_errors();
}

// Killed for good: monitor retries until --frame-timeout has passed since the last frame, then
// stops with the stall (exit 3).
TEST_F(Rtsp, ServerThatNeverReturnsStopsWithinTheFrameTimeout) {
  std::optional<RtspServer> server(std::in_place, video_, 0, fixture_->dir);
  const std::string url = server->url();
  const std::vector<json> lines = stop_mid_stream(url, [&] { server.reset(); });
  expect_error(url, "the stream stalled: no frame for 2 s after " +
                        std::to_string(lines.size() + 1) +
                        " frames \\(--frame-timeout\\), [1-9][0-9]* reconnects tried");
}

// Stopped (SIGSTOP), the connection open and silent: FFmpeg's read timeout ends the wait at
// --frame-timeout, with no reconnect tried (the timeout has passed).
TEST_F(Rtsp, StalledServerStopsMonitorAtTheFrameTimeout) {
  RtspServer server(video_, 0, fixture_->dir);
  const std::vector<json> lines = stop_mid_stream(server.url(), [&] { server.signal(SIGSTOP); });
  server.signal(SIGCONT);
  expect_error(server.url(), "the stream stalled: no frame for 2 s after " +
                                 std::to_string(lines.size() + 1) +
                                 " frames \\(--frame-timeout\\)");
}

}  // namespace

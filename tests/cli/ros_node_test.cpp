// `wmfc ros` against a real ROS master: a `roscore` started by the test on a free port, the node
// fed by a rospy camera that plays the frames of a video (tests/cli/ros_camera.py), its
// published lines compared with `wmfc monitor` on the same video. The time axis of both is
// the pair index at --fps (time_s); latency_ms, a wall-clock measurement, is the one field left
// out. 5 to 15 s a test on 2 busy cores, most of it the master starting and the final line
// lingering.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdlib>

#include "tests/cli/spawn.h"
#include "tests/pipeline/live_fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::test::Child;
using wmfc::test::fixture_frames;
using wmfc::test::json_lines;
using wmfc::test::LiveFixture;
using wmfc::test::read_file;
using wmfc::test::shell_output;
using wmfc::test::spawn;
using wmfc::test::spawn_wmfc;
using wmfc::test::wait_exit;
using wmfc::test::wait_until;
using wmfc::test::without_latency;
using wmfc::test::write_png_frames;

namespace {

// A TCP port nothing listens on now (the kernel's choice).
int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof a;
  ::bind(s, reinterpret_cast<sockaddr*>(&a), size);
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &size);
  ::close(s);
  return ntohs(a.sin_port);
}

bool accepts_connections(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = ::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return ok;
}

// A roscore on a free port, its home and logs in `dir`. Stopped (SIGINT, as a user would) when
// destroyed.
class RosCore {
 public:
  explicit RosCore(const fs::path& dir) : dir_(dir), port_(free_port()) {
    fs::create_directories(dir_);
    use();
    if (!fs::exists(WMFC_ROSCORE)) return;  // RosNode::SetUp says so
    child_ = spawn({WMFC_ROSCORE, "-p", std::to_string(port_)}, -1, dir_ / "roscore.out",
                   dir_ / "roscore.err");
    up_ = wait_until([&] { return accepts_connections(port_); }, 30);
  }
  ~RosCore() { stop(); }
  // Points this process's environment, and so every child's, at this master.
  void use() const {
    ::setenv("ROS_MASTER_URI", uri().c_str(), 1);
    ::setenv("ROS_HOME", (dir_ / "ros_home").c_str(), 1);
    ::setenv("ROS_LOG_DIR", (dir_ / "ros_log").c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);  // the container's host name need not resolve
  }
  bool up() const { return up_; }
  std::string uri() const { return "http://localhost:" + std::to_string(port_); }
  void stop() {
    if (child_.pid < 0) return;
    ::kill(child_.pid, SIGINT);
    wait_exit(child_, 15);
    child_.pid = -1;
  }
  std::string log() const { return read_file(child_.err); }

 private:
  fs::path dir_;
  int port_;
  Child child_;
  bool up_ = false;
};

class RosNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fixture_ = new LiveFixture();
    const fs::path& dir = fixture_->dir;
    const fs::path video = dir / "inspection.avi";
    wmfc::write_video(video, fixture_frames(12), 10.0);
    // The camera plays what the binary decodes from the video, as lossless PNG files.
    const std::vector<cv::Mat> decoded = wmfc::read_video(video).frames;
    frames_ = dir / "frames";
    write_png_frames(decoded, frames_);
    // Thresholds between the offline scores: the success detector fires within the video.
    bands_ = fixture_->write_midway_bands("mid.json", decoded).file;
    int code = -1;
    monitor_ = new std::vector<json>(
        json_lines(shell_output(std::string(WMFC_BINARY) + " monitor --bands " + bands_.string() +
                                    " --source " + video.string() + " 2>/dev/null",
                                &code)));
    ASSERT_EQ(code, 0);
    core_ = new RosCore(dir / "core");
  }
  static void TearDownTestSuite() {
    delete core_;
    delete monitor_;
    delete fixture_;
  }

  void SetUp() override {
    ASSERT_TRUE(fs::exists(WMFC_ROSCORE))
        << "roscore not found (" << WMFC_ROSCORE << "): scripts/install_deps.sh installs ros-core";
    ASSERT_TRUE(core_->up()) << core_->log();
    core_->use();
  }

  // `wmfc ros` with `arguments` after the bands, its stdout and stderr in dir/NAME.out, .err.
  static Child node(const std::string& name, const std::vector<std::string>& arguments,
                    const std::string& topic = "/camera/image_raw") {
    std::vector<std::string> a{"ros",   "--bands", bands_.string(), "--image-topic", topic,
                               "--fps", "10"};
    // Time for the final line to reach the camera on a loaded machine (the default is 1 s).
    a.insert(a.end(), {"--linger", "3"});
    a.insert(a.end(), arguments.begin(), arguments.end());
    return spawn_wmfc(a, -1, fixture_->dir / (name + ".out"), fixture_->dir / (name + ".err"));
  }
  // The camera and listener playing `frames` (`camera_options`: ros_camera.py's); what it
  // received goes to dir/NAME.received.
  static Child camera(const std::string& name, const fs::path& frames = frames_,
                      const std::vector<std::string>& camera_options = {}) {
    std::vector<std::string> a{"/usr/bin/python3",
                               std::string(WMFC_SOURCE_DIR) + "/tests/cli/ros_camera.py",
                               "--frames",
                               frames.string(),
                               "--out",
                               (fixture_->dir / (name + ".received")).string()};
    a.insert(a.end(), camera_options.begin(), camera_options.end());
    return spawn(a, -1, fixture_->dir / (name + ".camera.out"),
                 fixture_->dir / (name + ".camera.err"));
  }
  static std::vector<json> lines_of(const fs::path& file) { return json_lines(read_file(file)); }
  // Whole lines in `file` so far (a line being written is not one yet).
  static std::size_t line_count(const fs::path& file) {
    const std::string text = read_file(file);
    return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
  }

  static LiveFixture* fixture_;
  static fs::path frames_, bands_;
  static std::vector<json>* monitor_;  // `wmfc monitor --source <video>`'s lines
  static RosCore* core_;
};

LiveFixture* RosNode::fixture_ = nullptr;
fs::path RosNode::frames_;
fs::path RosNode::bands_;
std::vector<json>* RosNode::monitor_ = nullptr;
RosCore* RosNode::core_ = nullptr;

TEST_F(RosNode, PublishesTheLinesOfMonitorOnTheSameVideo) {
  ASSERT_EQ(monitor_->size(), 12u);
  // --trim 12: the inspection ends with the video's last frame, as monitor's does.
  const Child wmfc = node("trim", {"--trim", "12"});
  const Child cam = camera("trim");
  const int camera_code = wait_exit(cam, 60);
  const int code = wait_exit(wmfc, 30);
  ASSERT_EQ(camera_code, 0) << read_file(cam.err) << read_file(wmfc.err);
  ASSERT_EQ(code, 0) << read_file(wmfc.err);
  const std::vector<json> received = lines_of(fixture_->dir / "trim.received");
  ASSERT_EQ(received.size(), 12u);
  EXPECT_EQ(without_latency(received), without_latency(*monitor_));
  // A decision that came within the video, not the (0,0) rule at its end.
  EXPECT_EQ(received.back().at("event"), "final");
  EXPECT_FALSE(received.back().at("detection").is_null()) << received.back();
  // stdout holds the lines as published, latency_ms included, and nothing else.
  EXPECT_EQ(lines_of(wmfc.out), received);
  EXPECT_EQ(line_count(wmfc.out), 12u) << read_file(wmfc.out);
  EXPECT_NE(read_file(wmfc.err).find("latency frame arrival -> decision published: p50"),
            std::string::npos);
}

TEST_F(RosNode, CompressedFramesGiveTheSameLines) {
  // The PNG files' bytes as sensor_msgs/CompressedImage: lossless, the same pixels.
  const Child wmfc = node("png", {"--trim", "12"}, "/camera/image/compressed");
  const Child cam =
      camera("png", frames_, {"--compressed", "--image-topic", "/camera/image/compressed"});
  const int camera_code = wait_exit(cam, 60);
  ASSERT_EQ(wait_exit(wmfc, 30), 0) << read_file(wmfc.err);
  ASSERT_EQ(camera_code, 0) << read_file(cam.err);
  EXPECT_EQ(without_latency(lines_of(fixture_->dir / "png.received")), without_latency(*monitor_));
}

TEST_F(RosNode, SigintEndsTheInspectionWithTheLatchedFinalLine) {
  const Child wmfc = node("sigint", {});
  const Child cam = camera("sigint");
  // Every frame classified: the node waits for the next one until it is told to stop.
  ASSERT_TRUE(wait_until([&] { return line_count(wmfc.out) == 11; }, 60))
      << read_file(wmfc.err) << read_file(cam.err);
  ::kill(wmfc.pid, SIGINT);
  const int code = wait_exit(wmfc, 30);
  const int camera_code = wait_exit(cam, 30);
  ASSERT_EQ(code, 0) << read_file(wmfc.err);
  ASSERT_EQ(camera_code, 0) << read_file(cam.err);
  EXPECT_EQ(without_latency(lines_of(fixture_->dir / "sigint.received")),
            without_latency(*monitor_));
  EXPECT_NE(read_file(wmfc.err).find(", interrupted"), std::string::npos) << read_file(wmfc.err);
}

TEST_F(RosNode, AFrameOfAnotherSizeStopsTheNodeAsItStopsMonitor) {
  // Frames 0-5 of the video, then half-size frames: another camera mode mid-inspection.
  const fs::path mixed = fixture_->dir / "mixed";
  fs::create_directories(mixed);
  for (const auto& entry : fs::directory_iterator(frames_)) {
    cv::Mat frame = cv::imread(entry.path().string());
    if (entry.path().filename().string() >= "0006.png") cv::resize(frame, frame, {48, 24});
    cv::imwrite((mixed / entry.path().filename()).string(), frame);
  }
  const Child wmfc = node("mixed", {});
  const Child cam = camera("mixed", mixed);
  const int code = wait_exit(wmfc, 60);
  ::kill(cam.pid, SIGTERM);
  wait_exit(cam, 10);
  EXPECT_EQ(code, 3);
  EXPECT_NE(read_file(wmfc.err).find("wmfc: error: /camera/image_raw: frame 6 is 48x24, but the "
                                     "stream began with 96x48 frames"),
            std::string::npos)
      << read_file(wmfc.err);
  // The lines of the pairs before it, no final line.
  const std::vector<json> lines = lines_of(wmfc.out);
  ASSERT_EQ(lines.size(), 5u);
  const std::vector<json> expected = without_latency(*monitor_);
  EXPECT_EQ(without_latency(lines), std::vector<json>(expected.begin(), expected.begin() + 5));
}

TEST_F(RosNode, EndsWhenTheMasterGoesAway) {
  // A master of its own, so that the suite's stays up.
  RosCore own(fixture_->dir / "own");
  ASSERT_TRUE(own.up()) << own.log();
  const Child wmfc = node("master", {"--frame-timeout", "0"});
  ASSERT_TRUE(
      wait_until([&] { return read_file(wmfc.err).find("frames from") != std::string::npos; }, 30))
      << read_file(wmfc.err);
  own.stop();
  // No frame came: the stream ended before a decision could be made.
  EXPECT_EQ(wait_exit(wmfc, 15), 3);
  const std::string err = read_file(wmfc.err);
  EXPECT_NE(err.find("went away after 0 frames; the inspection ends"), std::string::npos) << err;
  EXPECT_NE(err.find("the stream ended after 0 frames"), std::string::npos) << err;
}

TEST_F(RosNode, NoMasterIsAClearError) {
  ::setenv("ROS_MASTER_URI", ("http://localhost:" + std::to_string(free_port())).c_str(), 1);
  const Child wmfc = node("nomaster", {});
  EXPECT_EQ(wait_exit(wmfc, 30), 3);
  EXPECT_NE(read_file(wmfc.err).find("wmfc: error: no ROS master answers at http://localhost:"),
            std::string::npos)
      << read_file(wmfc.err);
}

}  // namespace

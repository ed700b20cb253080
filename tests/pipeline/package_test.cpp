// The installed package as a robot team uses it: `cmake --install` into a fresh prefix, the
// separate project examples/robot_client configured with find_package(wmfc) and built against it,
// run on a recorded inspection; and examples/robot_client/serve_client.py (standard library
// only) against `wmfc serve`. Both must give the decision of the in-process detector.
#include <gtest/gtest.h>
#include <signal.h>

#include <opencv2/imgcodecs.hpp>

#include "core/video.h"
#include "pipeline/inspection.h"
#include "tests/cli/spawn.h"
#include "tests/pipeline/live_fixture.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace wmfc::test;

// The final decision of the in-process detector on `frames` at 10 fps.
json in_process_final(const fs::path& bands, const std::vector<cv::Mat>& frames) {
  const wmfc::Detector detector = wmfc::Detector::load(bands);
  wmfc::Inspection inspection = detector.inspect(10);
  for (const cv::Mat& frame : frames)
    inspection.push(frame);
  return inspection.finish().json;
}

// The fields a client acts on.
json decision_of(const json& final) {
  return {{"decision", final.at("decision")},
          {"action", final.at("action")},
          {"undecided", final.at("undecided")},
          {"pairs", final.at("pairs")},
          {"detection", final.at("detection")}};
}

class Package : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::vector<cv::Mat> frames = fixture_frames(12);
    bands = fixture.write_midway_bands("bands.json", frames).file;
    video = fixture.dir / "inspection.avi";
    wmfc::write_video(video, frames, 10.0);
    decoded = wmfc::read_video(video).frames;  // what a client reading the file sees
  }

  LiveFixture fixture;
  fs::path bands, video;
  std::vector<cv::Mat> decoded;
};

TEST_F(Package, InstalledPackageBuildsTheRobotClientWhichClassifiesAVideo) {
  const fs::path prefix = fixture.dir / "prefix";
  const fs::path build = fixture.dir / "robot_client";
  int code = -1;
  const std::string install = shell_output(
      "cmake --install " + std::string(WMFC_BUILD_DIR) + " --prefix " + prefix.string() + " 2>&1",
      &code);
  ASSERT_EQ(code, 0) << install;
  for (const char* file : {"bin/wmfc", "lib/cmake/wmfc/wmfcConfig.cmake",
                           "include/wmfc/pipeline/inspection.h", "lib/libwmfc_pipeline.a"}) {
    EXPECT_TRUE(fs::exists(prefix / file)) << file;
  }
  const std::string configure = shell_output(
      "cmake -S " + std::string(WMFC_SOURCE_DIR) + "/examples/robot_client -B " + build.string() +
          " -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=" + prefix.string() + " 2>&1",
      &code);
  ASSERT_EQ(code, 0) << configure;
  const std::string compile = shell_output("cmake --build " + build.string() + " 2>&1", &code);
  ASSERT_EQ(code, 0) << compile;

  const std::string out =
      shell_output((build / "robot_client").string() + " " + bands.string() + " " + video.string() +
                       " 10 2>" + (fixture.dir / "robot.err").string(),
                   &code);
  ASSERT_EQ(code, 0) << read_file(fixture.dir / "robot.err");
  const std::vector<json> lines = json_lines(out);
  ASSERT_EQ(lines.size(), 12u) << out;  // 11 pairs and the final line
  EXPECT_EQ(lines.front().at("event"), "pair");
  EXPECT_EQ(decision_of(lines.back()), decision_of(in_process_final(bands, decoded)));
  EXPECT_NE(read_file(fixture.dir / "robot.err").find("robot_client: "), std::string::npos);
}

TEST_F(Package, PythonClientOfServeGetsTheSameDecision) {
  std::string frame_args;
  for (std::size_t i = 0; i < decoded.size(); ++i) {
    const fs::path png = fixture.dir / ("frame" + std::to_string(i) + ".png");
    cv::imwrite(png.string(), decoded[i]);
    frame_args += " " + png.string();
  }
  wmfc::test::Child server =
      wmfc::test::spawn_wmfc({"serve", "--bands", bands.string(), "--port", "0"}, -1,
                             fixture.dir / "serve.out", fixture.dir / "serve.err");
  ASSERT_TRUE(
      wmfc::test::wait_until([&] { return !json_lines(read_file(server.out)).empty(); }, 60))
      << read_file(server.err);
  const std::string url = json_lines(read_file(server.out)).front().at("url");
  const std::string client = "/usr/bin/python3 " + std::string(WMFC_SOURCE_DIR) +
                             "/examples/robot_client/serve_client.py ";
  int code = -1;
  const std::string out = shell_output(client + url + frame_args + " --fps 10", &code);
  // An error answer: one frame makes no pair.
  int one_code = -1;
  const std::string one =
      shell_output(client + url + " " + (fixture.dir / "frame0.png").string() + " 2>&1", &one_code);
  ::kill(server.pid, SIGINT);
  EXPECT_EQ(wmfc::test::wait_exit(server, 20), 0);
  ASSERT_EQ(code, 0) << out;
  EXPECT_EQ(decision_of(json::parse(out)), decision_of(in_process_final(bands, decoded)));
  EXPECT_EQ(one_code, 3) << one;
  EXPECT_EQ(one.rfind("serve_client: 400: ", 0), 0u) << one;
  EXPECT_NE(one.find("a decision needs two or more frames, got 1"), std::string::npos) << one;
}

}  // namespace

// robot_client BANDS VIDEO [FPS]: classifies one recorded inspection frame by frame with the
// embedded detector, as a robot's control loop would with its camera, and acts on the first
// decision. Prints one JSON line per frame pair and the final decision, as `wmfc monitor` does.
#include <pipeline/inspection.h>

#include <opencv2/videoio.hpp>

#include <cstdio>
#include <exception>
#include <optional>
#include <string>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: robot_client BANDS VIDEO [FPS]\n");
    return 2;
  }
  try {
    const wmfc::Detector detector = wmfc::Detector::load(argv[1]);
    cv::VideoCapture camera(argv[2]);
    if (!camera.isOpened()) {
      std::fprintf(stderr, "robot_client: %s: cannot open the video\n", argv[2]);
      return 3;
    }
    const double fps = argc > 3 ? std::stod(argv[3]) : camera.get(cv::CAP_PROP_FPS);
    wmfc::Inspection inspection = detector.inspect(fps);
    bool acted = false;
    for (cv::Mat frame; camera.read(frame);) {
      const std::optional<wmfc::PairResult> pair = inspection.push(frame);
      if (!pair) continue;
      std::printf("%s\n", pair->json.dump().c_str());
      if (pair->action && !acted) {
        // Here the robot would proceed, come back later, or zoom in and try again.
        std::fprintf(stderr, "robot_client: %s at %.1f s: %s\n", pair->state.c_str(), pair->seconds,
                     pair->action->c_str());
        acted = true;
      }
    }
    const wmfc::InspectionResult result = inspection.finish();
    std::printf("%s\n", result.json.dump().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "robot_client: %s\n", e.what());
    return 3;
  }
}

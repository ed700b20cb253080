// `wmfc ros`: the live detector as a ROS 1 node (pipeline/ros_node.h). A JSON line per frame pair
// on stdout and on the decision topic, then the final line on stdout and, latched, on the final
// topic; the latency summary on stderr (docs/runtime.md, "wmfc ros").
#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/interrupt.h"
#include "pipeline/stages.h"

namespace wmfc::cli {
namespace {

struct RosArgs {
  DetectorArgs detector;
  stage::RosNodeRequest request;
};

void ros_node(RosArgs& args) {
  install_stop_signals();
  args.request.bands = args.detector.bands;
  args.request.detector = args.detector.options;
  const MonitorSummary s = stage::ros_node(args.request, stdout);
  std::fprintf(stderr,
               "wmfc ros: %s: %s (%s) after %lld frames, %lld pairs in %.2f s%s\n"
               "wmfc ros: latency frame arrival -> decision published: %s\n",
               args.request.node.image_topic.c_str(),
               s.final.at("decision").get<std::string>().c_str(),
               s.final.at("action").get<std::string>().c_str(), static_cast<long long>(s.frames),
               static_cast<long long>(s.pairs), s.seconds, s.interrupted ? ", interrupted" : "",
               s.latency.summary().c_str());
}

}  // namespace

void add_ros_command(CLI::App& app, Registry& registry) {
  static RosArgs args;
  CLI::App* command = registry.add(
      app, "ros",
      "classify an inspection live as a ROS 1 node: frames from an image topic, a JSON line per "
      "frame pair on a topic and stdout, the final class latched",
      [] { ros_node(args); }, kLive);
  add_detector_options(command, args.detector);
  command
      ->add_option("--image-topic", args.request.node.image_topic,
                   "the camera's sensor_msgs/Image or sensor_msgs/CompressedImage topic")
      ->required();
  command
      ->add_option("--fps", args.request.node.monitor.fps,
                   "frame rate of the camera (a topic reports none; time stamps are not read)")
      ->required()
      ->check(CLI::PositiveNumber);
  command->add_option("--decision-topic", args.request.node.decision_topic,
                      "std_msgs/String topic of the pair lines");
  command->add_option("--final-topic", args.request.node.final_topic,
                      "std_msgs/String topic of the final line (latched)");
  command->add_option("--node-name", args.request.node.node_name, "the node's ROS name");
  command
      ->add_option("--frame-timeout", args.request.node.frame_timeout_s,
                   "seconds without a frame after which the node stops (exit 3, the stream "
                   "stalled); 0 = wait as long as it takes")
      ->check(CLI::Range(0.0, 86400.0));
  command
      ->add_option("--linger", args.request.node.linger_s,
                   "seconds the node stays up after the final line so that subscribers get it")
      ->check(CLI::Range(0.0, 3600.0));
  add_inspection_end_options(command, args.request.node.monitor);
}

}  // namespace wmfc::cli

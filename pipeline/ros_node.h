// `wmfc ros`: the live detector as a ROS 1 node (roscpp, an optional build component: CMake
// option WMFC_ROS, on when Debian's libroscpp-dev, libstd-msgs-dev and libtopic-tools-dev are found
// together with the bag libraries, whose image decoding it shares; core/ros_image.h). The node
// subscribes to a camera's sensor_msgs/Image or sensor_msgs/CompressedImage topic and runs the
// monitor loop (run_monitor) on the frames as they arrive; each line monitor would write goes to
// `out` as monitor writes it and is published as a std_msgs/String holding that JSON line: pair
// lines on the decision topic, the final line on the final topic, latched (docs/runtime.md, "wmfc
// ros").
#pragma once

#include <cstdio>
#include <string>

#include "pipeline/live.h"

namespace wmfc {

struct RosNodeOptions {
  std::string image_topic;                         // sensor_msgs/Image or CompressedImage
  std::string decision_topic = "/wmfc/decisions";  // one std_msgs/String per frame pair
  std::string final_topic = "/wmfc/final";         // the final line, latched
  std::string node_name = "wmfc";
  // Seconds without a frame (the first one included) after which the node stops with DataError
  // "the stream stalled"; 0 = wait as long as it takes.
  double frame_timeout_s = 30;
  // Seconds the node stays up after publishing the final line, so that its subscribers receive
  // it; a signal during them does not cut them short (a second one exits at once).
  double linger_s = 1;
  MonitorOptions monitor;  // fps (> 0: a topic reports none), until_decision, trim_frames
};

// UsageError "built without ROS support" in a build without the node; nothing otherwise.
void check_ros_node_support();

// Joins the ROS master of ROS_MASTER_URI as `options.node_name` and classifies the frames of the
// image topic until the inspection ends: at the first decision (until_decision), after the kept
// frames of trim_frames, at SIGINT/SIGTERM, when the master goes away or the node is shut down
// (rosnode kill); then the final line from the pairs so far, as monitor ends its stream. Errors
// are monitor's (a frame of another size than the first, fewer than two kept frames, a stall),
// and DataError when no master answers, for a message that is not an image or cannot be decoded;
// UsageError for bad options or names and in a build without ROS support.
MonitorSummary run_ros_node(const DetectorParts& detector, const RosNodeOptions& options,
                            std::FILE* out);

}  // namespace wmfc

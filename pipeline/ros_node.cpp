#include "pipeline/ros_node.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <exception>
#include <optional>
#include <thread>

#include "core/errors.h"
#include "core/interrupt.h"

#ifdef WMFC_HAVE_ROS
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_msgs/String.h>
#include <topic_tools/shape_shifter.h>

#include "core/ros_image.h"
#endif

namespace wmfc {

#ifdef WMFC_HAVE_ROS

namespace {

using Clock = std::chrono::steady_clock;

// How long one wait for a frame blocks before it looks at the stop signal again, and how often
// it asks whether the master is still there.
constexpr double kPollSeconds = 0.05;
constexpr double kMasterCheckSeconds = 1.0;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The frames of an image topic in the order they arrive. The subscriber takes either image
// type (topic_tools::ShapeShifter) and keeps every message (queue size 0): a dropped frame would
// shift every later pair's time. Its callback runs on the caller's thread, inside next(). While
// frames come, the master is asked every kMasterCheckSeconds whether it is still there.
class TopicSource final : public FrameSource {
 public:
  TopicSource(ros::NodeHandle& node, const std::string& topic, double timeout_s)
      : name_(topic), timeout_s_(timeout_s) {
    subscriber_ = node.subscribe(topic, 0, &TopicSource::receive, this);
  }

  std::optional<cv::Mat> next() override {
    const auto start = Clock::now();
    while (frames_.empty() && !error_) {
      if (stop_signal_received() || !ros::ok()) return std::nullopt;
      if (seconds_since(master_checked_) >= kMasterCheckSeconds) {
        master_checked_ = Clock::now();
        if (!ros::master::check()) {
          spdlog::warn("{}: the ROS master at {} went away after {} frames; the inspection ends",
                       name_, ros::master::getURI(), taken_);
          return std::nullopt;
        }
      }
      // One message at a time: it is decoded here, as monitor decodes a file's next frame.
      ros::getGlobalCallbackQueue()->callOne(ros::WallDuration(kPollSeconds));
      if (!frames_.empty() || error_) break;
      if (timeout_s_ > 0 && seconds_since(start) >= timeout_s_) {
        throw DataError(fmt::format(
            "{}: the stream stalled: no frame for {} s after {} frames (--frame-timeout)", name_,
            timeout_s_, taken_));
      }
    }
    // The frames that came before a bad message are classified first, as monitor reads a file.
    if (frames_.empty()) std::rethrow_exception(error_);
    cv::Mat frame = std::move(frames_.front());
    frames_.pop_front();
    ++taken_;
    return frame;
  }
  double fps() const override { return 0; }
  const std::string& name() const override { return name_; }

 private:
  void receive(const topic_tools::ShapeShifter::ConstPtr& message) {
    if (error_) return;
    const std::string what = fmt::format("{}: message {}", name_, received_++);
    try {
      frames_.push_back(read_image_message(*message, what).frame);
    } catch (const ros::Exception& e) {
      error_ = std::make_exception_ptr(DataError(what + ": unreadable message (" + e.what() + ")"));
    } catch (const Error&) {
      error_ = std::current_exception();
    }
  }

  std::string name_;
  double timeout_s_;
  ros::Subscriber subscriber_;
  std::deque<cv::Mat> frames_;  // received, not yet taken
  std::exception_ptr error_;    // the first bad message's error; later messages are dropped
  std::int64_t received_ = 0;
  std::int64_t taken_ = 0;
  Clock::time_point master_checked_ = Clock::now();
};

void check_options(const RosNodeOptions& o) {
  if (o.image_topic.empty()) throw UsageError("--image-topic: must name a topic");
  if (!(o.frame_timeout_s >= 0)) {
    throw UsageError(
        fmt::format("--frame-timeout: must be >= 0 seconds, got {}", o.frame_timeout_s));
  }
  if (!(o.linger_s >= 0) || !std::isfinite(o.linger_s)) {
    throw UsageError(fmt::format("--linger: must be >= 0 seconds, got {}", o.linger_s));
  }
}

// Joins the master as `name`; our own SIGINT/SIGTERM handlers stay (core/interrupt.h).
void join_master(const std::string& name) {
  try {
    ros::init(ros::M_string{}, name, ros::init_options::NoSigintHandler);
  } catch (const ros::InvalidNameException& e) {
    throw UsageError(fmt::format("--node-name: '{}' is not a ROS name ({})", name, e.what()));
  }
  if (!ros::master::check()) {
    throw DataError(fmt::format(
        "no ROS master answers at {} (ROS_MASTER_URI): start roscore, or point ROS_MASTER_URI "
        "at the robot's master",
        ros::master::getURI()));
  }
}

}  // namespace

void check_ros_node_support() {}

MonitorSummary run_ros_node(const DetectorParts& detector, const RosNodeOptions& options,
                            std::FILE* out) {
  check_options(options);
  join_master(options.node_name);
  // The node leaves the master however the inspection ends, an error included.
  struct Shutdown {
    ~Shutdown() { ros::shutdown(); }
  } shutdown;
  MonitorSummary summary;
  {
    ros::NodeHandle node;
    ros::Publisher decisions;
    ros::Publisher final;
    try {
      decisions = node.advertise<std_msgs::String>(options.decision_topic, 1000);
      final = node.advertise<std_msgs::String>(options.final_topic, 1, /*latch=*/true);
    } catch (const ros::InvalidNameException& e) {
      throw UsageError(std::string("topic name: ") + e.what());
    }
    TopicSource source(node, options.image_topic, options.frame_timeout_s);
    spdlog::info(
        "wmfc ros: node {} at {}: frames from {}, pair lines on {}, the final line on {} "
        "(latched)",
        ros::this_node::getName(), ros::master::getURI(), options.image_topic, decisions.getTopic(),
        final.getTopic());
    const auto publish = [&](const nlohmann::json& line) {
      write_json_line(out, line);
      std_msgs::String message;
      message.data = line.dump();
      (line.at("event") == "final" ? final : decisions).publish(message);
    };
    summary = run_monitor(detector, source, options.monitor, publish);
    // Publishing only queues the message for each subscriber's connection; the node's network
    // thread sends it while the node stays up.
    const auto published = Clock::now();
    while (seconds_since(published) < options.linger_s && ros::ok())
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return summary;
}

#else

void check_ros_node_support() {
  throw UsageError(
      "this wmfc was built without ROS support (install libroscpp-dev, libstd-msgs-dev and "
      "libtopic-tools-dev, scripts/install_deps.sh, and rebuild)");
}

MonitorSummary run_ros_node(const DetectorParts&, const RosNodeOptions&, std::FILE*) {
  check_ros_node_support();
  return {};
}

#endif

}  // namespace wmfc

// `wmfc monitor`: live classification of one inspection from a camera, a stream, a video file, a
// frame folder or raw frames on stdin. One JSON line per frame pair on stdout, then the final
// decision (stage::monitor); the latency summary on stderr (docs/runtime.md).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/interrupt.h"
#include "pipeline/stages.h"

namespace wmfc::cli {
namespace {

struct MonitorArgs {
  DetectorArgs detector;
  std::string raw_size;
  stage::MonitorRequest request;
};

void monitor(MonitorArgs& args) {
  install_stop_signals();
  stage::MonitorRequest& request = args.request;
  const std::string pixel_format = request.raw.pixel_format;
  if (!args.raw_size.empty()) request.raw = parse_raw_size(args.raw_size, "--raw-size");
  request.raw.pixel_format = pixel_format;
  request.bands = args.detector.bands;
  request.detector = args.detector.options;
  const stage::MonitorResult r = stage::monitor(request, stdout);
  const MonitorSummary& s = r.summary;
  const std::string gaps =
      s.gaps > 0 ? fmt::format(", {} gap{} (the stream reconnected)", s.gaps, s.gaps > 1 ? "s" : "")
                 : "";
  std::fprintf(
      stderr,
      "wmfc monitor: %s: %s (%s) after %lld frames, %lld pairs in %.2f s (%.1f pairs/s)%s%s\n"
      "wmfc monitor: latency frame arrival -> decision line: %s\n"
      "wmfc monitor: peak resident memory %.0f MiB\n",
      r.source.c_str(), s.final.at("decision").get<std::string>().c_str(),
      s.final.at("action").get<std::string>().c_str(), static_cast<long long>(s.frames),
      static_cast<long long>(s.pairs), s.seconds,
      s.seconds > 0 ? static_cast<double>(s.pairs) / s.seconds : 0.0, gaps.c_str(),
      s.interrupted ? ", interrupted" : "", s.latency.summary().c_str(),
      static_cast<double>(peak_resident_bytes()) / (1 << 20));
}

}  // namespace

void add_monitor_command(CLI::App& app, Registry& registry) {
  static MonitorArgs args;
  // A live source that sends nothing for 30 s has stopped (the library's default waits forever).
  args.request.source_options.frame_timeout_s = 30;
  args.request.source_options.reconnect = true;  // a robot's camera stream that drops out
  CLI::App* command = registry.add(
      app, "monitor",
      "classify an inspection live, frame by frame (JSON line per frame pair on stdout)",
      [] { monitor(args); }, kLive);
  add_detector_options(command, args.detector);
  command
      ->add_option("--source", args.request.source,
                   "video file, frame folder, ROS 1 bag (.bag), ROS 2 bag (.mcap), /dev/videoN, "
                   "stream URL, or - for "
                   "raw frames on stdin")
      ->required();
  command->add_option("--topic", args.request.source_options.topic,
                      "a ROS bag's image topic, .bag or .mcap (default: the bag's only one)");
  command
      ->add_option("--fps", args.request.options.fps,
                   "frame rate of the source (0 = what the source reports; needed for stdin "
                   "and frame folders)")
      ->check(CLI::NonNegativeNumber);
  command->add_option("--raw-size", args.raw_size, "stdin frames: WIDTHxHEIGHT");
  command
      ->add_option("--frame-timeout", args.request.source_options.frame_timeout_s,
                   "seconds without data on stdin or without a frame from a stream URL (reconnects "
                   "included) after which monitor stops (exit 3, the stream stalled); 0 = wait "
                   "as long as it takes")
      ->check(CLI::Range(0.0, 86400.0));
  command->add_option("--raw-format", args.request.raw.pixel_format,
                      "stdin frames: bgr24 | rgb24 | gray8");
  add_inspection_end_options(command, args.request.options);
}

}  // namespace wmfc::cli

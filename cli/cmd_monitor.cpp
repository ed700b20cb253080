// `wmfc monitor`: live classification of one inspection from a camera, a stream, a video file, a
// frame folder or raw frames on stdin. One JSON line per frame pair on stdout, then the final
// decision; the latency summary on stderr (docs/runtime.md).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/interrupt.h"
#include "pipeline/frame_source.h"
#include "pipeline/live.h"

namespace wmfc::cli {
namespace {

struct MonitorArgs {
  DetectorArgs detector;
  std::string source;
  double fps = 0;
  std::string raw_size;
  std::string raw_format = "bgr24";
  bool until_decision = false;
  std::int64_t trim_frames = -1;
  FrameSourceOptions source_options{30};
};

void monitor(const MonitorArgs& args) {
  install_stop_signals();
  RawFrameFormat raw;
  if (!args.raw_size.empty()) raw = parse_raw_size(args.raw_size, "--raw-size");
  raw.pixel_format = args.raw_format;
  const std::unique_ptr<FrameSource> source =
      open_frame_source(args.source, raw, args.source_options);
  const LiveDetector detector = load_live_detector(args.detector);

  MonitorOptions options;
  options.fps = args.fps;
  options.until_decision = args.until_decision;
  options.trim_frames = args.trim_frames;
  const MonitorSummary s = run_monitor(detector, *source, options, stdout);
  std::fprintf(
      stderr,
      "wmfc monitor: %s: %s (%s) after %lld frames, %lld pairs in %.2f s (%.1f pairs/s)%s\n"
      "wmfc monitor: latency frame arrival -> decision line: %s\n"
      "wmfc monitor: peak resident memory %.0f MiB\n",
      source->name().c_str(), s.final.at("decision").get<std::string>().c_str(),
      s.final.at("action").get<std::string>().c_str(), static_cast<long long>(s.frames),
      static_cast<long long>(s.pairs), s.seconds,
      s.seconds > 0 ? static_cast<double>(s.pairs) / s.seconds : 0.0,
      s.interrupted ? ", interrupted" : "", s.latency.summary().c_str(),
      static_cast<double>(peak_resident_bytes()) / (1 << 20));
}

}  // namespace

void add_monitor_command(CLI::App& app, Registry& registry) {
  static MonitorArgs args;
  CLI::App* command = registry.add(
      app, "monitor",
      "classify an inspection live, frame by frame (JSON line per frame pair on stdout)",
      [] { monitor(args); });
  add_detector_options(command, args.detector);
  command
      ->add_option("--source", args.source,
                   "video file, frame folder, /dev/videoN, stream URL, or - for raw frames on "
                   "stdin")
      ->required();
  command
      ->add_option("--fps", args.fps,
                   "frame rate of the source (0 = what the source reports; needed for stdin "
                   "and frame folders)")
      ->check(CLI::NonNegativeNumber);
  command->add_option("--raw-size", args.raw_size, "stdin frames: WIDTHxHEIGHT");
  command
      ->add_option("--frame-timeout", args.source_options.frame_timeout_s,
                   "seconds without data on stdin or from a stream URL after which monitor stops "
                   "(exit 3, the stream stalled); 0 = wait as long as it takes")
      ->check(CLI::Range(0.0, 86400.0));
  command->add_option("--raw-format", args.raw_format, "stdin frames: bgr24 | rgb24 | gray8");
  command->add_flag("--until-decision", args.until_decision,
                    "stop at the first frame pair that decides (a detector fired)");
  command
      ->add_option("--trim", args.trim_frames,
                   "classify at most this many kept frames (0 = all; -1 = data.trim_frames of "
                   "the calibrated experiment, as `wmfc eval` reads videos)")
      ->check(CLI::Range(std::int64_t{-1}, std::int64_t{1} << 40));
}

}  // namespace wmfc::cli

// `wmfc read SOURCE`: the gauge reader on a photo, a frame folder, a video, a camera or raw
// frames on stdin. One JSON line per frame read on stdout (docs/reader.md).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/errors.h"
#include "core/text.h"
#include "pipeline/live.h"
#include "pipeline/stages.h"

namespace wmfc::cli {
namespace fs = std::filesystem;

namespace {

struct ReadArgs {
  std::string source;
  std::string dial;
  std::string scale;
  int last = 0;
  std::string raw_size;
  std::string raw_format = "bgr24";
  std::string topic;
  reading::ReaderOptions reader;
};

std::vector<double> numbers(const std::string& text, const std::string& option,
                            const std::string& expected) {
  std::vector<double> out;
  for (const std::string& field : split(text, ',')) {
    const auto v = parse_number(field);
    if (!v || !std::isfinite(*v))
      throw UsageError(option + ": expected " + expected + ", got '" + text + "'");
    out.push_back(*v);
  }
  return out;
}

reading::Ellipse parse_dial(const std::string& text) {
  const std::string expected = "cx,cy,r or cx,cy,rx,ry,angle_deg (pixels, degrees)";
  const std::vector<double> v = numbers(text, "--dial", expected);
  if (v.size() != 3 && v.size() != 5)
    throw UsageError("--dial: expected " + expected + ", got '" + text + "'");
  reading::Ellipse e;
  e.center = {v[0], v[1]};
  e.rx = v[2];
  e.ry = v.size() == 5 ? v[3] : v[2];
  e.angle = v.size() == 5 ? v[4] * M_PI / 180.0 : 0.0;
  if (!(e.rx > 0) || !(e.ry > 0)) throw UsageError("--dial: radii must be > 0, got '" + text + "'");
  return e;
}

reading::GaugeScale parse_scale(const std::string& text) {
  const std::string expected = "start_deg,sweep_deg,min_value,max_value";
  const std::vector<double> v = numbers(text, "--scale", expected);
  if (v.size() != 4) throw UsageError("--scale: expected " + expected + ", got '" + text + "'");
  if (!(v[1] > 0 && v[1] <= 360))
    throw UsageError("--scale: sweep_deg must be in (0, 360], got '" + text + "'");
  return {v[0], v[1], v[2], v[3]};
}

void read(const ReadArgs& a) {
  stage::ReadRequest request;
  request.source = a.source;
  if (!a.dial.empty()) request.dial = parse_dial(a.dial);
  if (!a.scale.empty()) request.scale = parse_scale(a.scale);
  if (a.last < 0) throw UsageError("--last: must be >= 0, got " + std::to_string(a.last));
  request.last = a.last;
  if (!a.raw_size.empty()) request.raw = parse_raw_size(a.raw_size, "--raw-size");
  request.raw.pixel_format = a.raw_format;
  request.topic = a.topic;
  request.reader = a.reader;
  stage::read(request, [](std::int64_t frame, const reading::GaugeReading& reading) {
    nlohmann::json line = {{"frame", frame}};
    line.update(gauge_reading_json(reading));
    std::printf("%s\n", line.dump().c_str());
    std::fflush(stdout);
  });
}

}  // namespace

void add_read_command(CLI::App& app, Registry& registry) {
  static ReadArgs args;
  CLI::App* command = registry.add(
      app, "read",
      "read an analog gauge: needle angle, value and confidence per frame (one JSON line each)",
      [] { read(args); });
  command
      ->add_option("source", args.source,
                   "photo, video file, frame folder, ROS 1 bag (.bag), ROS 2 bag (.mcap), "
                   "/dev/videoN, stream URL, or - "
                   "for raw frames on stdin")
      ->required();
  command->add_option("--topic", args.topic,
                      "a ROS bag's image topic, .bag or .mcap (default: the bag's only one)");
  command->add_option("--dial", args.dial,
                      "the dial's outline in pixels: cx,cy,r or cx,cy,rx,ry,angle_deg (default: "
                      "find it in each frame)");
  command->add_option("--scale", args.scale,
                      "the scale: start_deg,sweep_deg,min_value,max_value (angles clockwise from "
                      "+x, image convention); without it `value` is null");
  command->add_option("--last", args.last, "read only the last N frames of the source (0 = all)")
      ->capture_default_str();
  command->add_option("--raw-size", args.raw_size, "stdin frames: WIDTHxHEIGHT");
  command->add_option("--raw-format", args.raw_format, "stdin frames: bgr24 | rgb24 | gray8")
      ->capture_default_str();
  command
      ->add_option("--max-view-angle", args.reader.max_view_angle_deg,
                   "refuse dials seen more obliquely than this (degrees)")
      ->capture_default_str();
  command
      ->add_option("--min-confidence", args.reader.min_confidence,
                   "refuse readings below this confidence")
      ->capture_default_str();
}

}  // namespace wmfc::cli

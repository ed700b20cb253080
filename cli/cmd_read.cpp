// `wmfc read SOURCE`: the gauge reader on a photo, a frame folder, a video, a camera or raw
// frames on stdin. One JSON line per frame read on stdout (docs/reader.md).
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/errors.h"
#include "core/text.h"
#include "pipeline/frame_source.h"
#include "pipeline/live.h"
#include "reading/reader.h"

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

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return fs::is_regular_file(p) &&
         (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif" ||
          ext == ".tiff" || ext == ".webp");
}

void run_read(const ReadArgs& a) {
  std::optional<reading::Ellipse> dial;
  if (!a.dial.empty()) dial = parse_dial(a.dial);
  std::optional<reading::GaugeScale> scale;
  if (!a.scale.empty()) scale = parse_scale(a.scale);
  if (a.last < 0) throw UsageError("--last: must be >= 0, got " + std::to_string(a.last));

  auto emit = [&](std::int64_t index, const cv::Mat& frame) {
    nlohmann::json line = {{"frame", index}};
    line.update(gauge_reading_json(reading::read_gauge(frame, dial, a.reader, scale)));
    std::printf("%s\n", line.dump().c_str());
    std::fflush(stdout);
  };

  if (is_image_file(a.source)) {
    const cv::Mat image = cv::imread(a.source, cv::IMREAD_COLOR);
    if (image.empty()) throw DataError(a.source + ": cannot decode image");
    emit(0, image);
    return;
  }
  RawFrameFormat raw;
  if (!a.raw_size.empty()) raw = parse_raw_size(a.raw_size, "--raw-size");
  raw.pixel_format = a.raw_format;
  const std::unique_ptr<FrameSource> source = open_frame_source(a.source, raw);
  std::deque<std::pair<std::int64_t, cv::Mat>> kept;
  std::int64_t index = 0;
  for (auto frame = source->next(); frame; frame = source->next(), ++index) {
    if (a.last == 0) {
      emit(index, *frame);
      continue;
    }
    kept.emplace_back(index, std::move(*frame));
    if (static_cast<int>(kept.size()) > a.last) kept.pop_front();
  }
  if (index == 0) throw DataError(source->name() + ": no frames");
  for (const auto& [i, frame] : kept)
    emit(i, frame);
}

}  // namespace

void add_read_command(CLI::App& app, Registry& registry) {
  static ReadArgs args;
  CLI::App* command = registry.add(
      app, "read",
      "read an analog gauge: needle angle, value and confidence per frame (one JSON line each)",
      [] { run_read(args); });
  command
      ->add_option("source", args.source,
                   "photo, video file, frame folder, /dev/videoN, stream URL, or - for raw frames "
                   "on stdin")
      ->required();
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

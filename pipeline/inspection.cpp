#include "pipeline/inspection.h"

#include <fmt/format.h>

#include <chrono>

#include "core/errors.h"
#include "eval/inspection_engine.h"
#include "pipeline/live.h"

namespace wmfc {

Detector::Detector(std::shared_ptr<const DetectorParts> live) : live_(std::move(live)) {}
Detector::Detector(const Detector&) = default;
Detector& Detector::operator=(const Detector&) = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;
Detector::~Detector() = default;

Detector Detector::load(const std::filesystem::path& bands_file, const DetectorOptions& options) {
  return Detector(std::make_shared<const DetectorParts>(load_detector_parts(bands_file, options)));
}

Inspection Detector::inspect(double fps) const {
  return Inspection(live_, live_->engine(fps));
}

int Detector::width() const {
  return live_->width;
}
int Detector::height() const {
  return live_->height;
}
std::int64_t Detector::skip() const {
  return live_->skip;
}

Inspection::Inspection(std::shared_ptr<const DetectorParts> live,
                       std::unique_ptr<InspectionEngine> engine)
    : live_(std::move(live)), engine_(std::move(engine)) {}
Inspection::Inspection(Inspection&&) noexcept = default;
Inspection& Inspection::operator=(Inspection&&) noexcept = default;
Inspection::~Inspection() = default;

std::optional<PairResult> Inspection::push(const cv::Mat& bgr) {
  const auto start = std::chrono::steady_clock::now();
  // The bands were calibrated on trajectories of data.trim_frames kept frames: later frames
  // are not classified (as `wmfc monitor` and `serve` stop reading them).
  const std::int64_t limit = live_->source_frames_for(live_->trim_frames);
  if (limit > 0 && frames_ >= limit) return std::nullopt;
  if (!last_frame_.empty() && bgr.size() != last_frame_.size()) {
    throw DataError(fmt::format(
        "frame {} is {}x{}, but the inspection began with {}x{} frames; one inspection has one "
        "resolution",
        frames_, bgr.cols, bgr.rows, last_frame_.cols, last_frame_.rows));
  }
  const std::optional<InspectionUpdate> update = engine_->push(bgr);
  last_frame_ = bgr;
  ++frames_;
  if (!update) return std::nullopt;
  PairResult r;
  r.pair = update->pair;
  r.frame = update->frame;
  r.seconds = update->seconds;
  r.score_success = update->scores[VideoClass::kSuccess];
  r.score_failure = update->scores[VideoClass::kFailure];
  r.state = update->state;
  if (update->action) r.action = to_string(*update->action);
  r.latency_ms = milliseconds_since(start);
  r.json = pair_json(*update);
  r.json["latency_ms"] = r.latency_ms;
  return r;
}

std::optional<PairResult> Inspection::push_bgr(const std::uint8_t* bytes, int width, int height,
                                               std::size_t stride) {
  if (bytes == nullptr || width <= 0 || height <= 0) {
    throw DataError(
        fmt::format("raw frame {}: no bytes or an empty size ({}x{})", frames_, width, height));
  }
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  if (stride != 0 && stride < row) {
    throw DataError(
        fmt::format("raw frame {}: stride {} is less than a row of {} pixels ({} bytes)", frames_,
                    stride, width, row));
  }
  const cv::Mat view(height, width, CV_8UC3, const_cast<std::uint8_t*>(bytes),
                     stride == 0 ? row : stride);
  return push(view.clone());
}

InspectionResult Inspection::finish() const {
  const InspectionUpdate u = engine_->finish();
  InspectionResult r;
  r.decision = u.state;
  r.action = u.action ? to_string(*u.action) : "";
  r.undecided = u.decision.undecided;
  r.frames = frames_;
  r.pairs = u.decision.pairs;
  r.json = final_json(u, frames_, last_frame_);
  return r;
}

}  // namespace wmfc

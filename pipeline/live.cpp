#include "pipeline/live.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <optional>

#include "calibration/bands.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/interrupt.h"
#include "pipeline/detector.h"

namespace wmfc {
namespace fs = std::filesystem;

std::unique_ptr<InspectionEngine> DetectorParts::engine(double fps) const {
  if (!(fps > 0) || !std::isfinite(fps)) {
    throw UsageError(fmt::format("frame rate: must be > 0, got {}", fps));
  }
  InspectionOptions options;
  options.width = width;
  options.height = height;
  options.timing = PairTiming{fps, skip};
  return std::make_unique<InspectionEngine>(
      tokenizer, PerClass<std::shared_ptr<const PairScorer>>{success, failure}, *decider, options);
}

std::int64_t DetectorParts::source_frames_for(std::int64_t kept) const {
  return kept > 0 ? (kept - 1) * skip + 1 : 0;
}

DetectorParts load_detector_parts(const fs::path& bands_file, const DetectorOptions& options) {
  const double quantile = options.quantile;
  if (!(quantile > 0 && quantile <= 1)) {
    throw UsageError(fmt::format("quantile: must be in (0, 1], got {}", quantile));
  }
  const Bands bands = read_bands(bands_file);
  const Experiment e = experiment_of(bands);
  const std::string key = options.detector.empty() ? e.eval.options.detector : options.detector;
  const std::optional<Combination> combination =
      is_combination_key(key) ? std::optional<Combination>(parse_combination(key)) : std::nullopt;
  const std::vector<std::string> metrics =
      combination ? combination->metrics : std::vector<std::string>{key};
  // The decision before any model is loaded: a wrong --detector or bands without one of its
  // metrics fail at once.
  std::vector<DecisionFunction> functions;
  for (const std::string& metric : metrics) {
    functions.emplace_back(PerClass<MetricBand>{bands.band(VideoClass::kSuccess, metric),
                                                bands.band(VideoClass::kFailure, metric)},
                           quantile);
    functions.back().set_undecided_as(e.eval.options.tables.undecided_as);  // as eval reads (0,0)
  }
  DetectorParts d;
  if (combination) {
    d.decider = std::make_shared<const Decider>(
        CombinedDecisionFunction(*combination, std::move(functions)));
    for (const std::string& note : d.decider->combination().silent_detector_notes())
      spdlog::warn("{}: {}", bands_file.string(), note);
  } else {
    d.decider = std::make_shared<const Decider>(std::move(functions.front()));
  }
  const DetectorModels models = open_detector(bands, metrics, e);
  log_threshold_notes(bands, metrics, {quantile});
  d.tokenizer = models.tokenizer;
  d.success = models.success;
  d.failure = models.failure;
  d.width = e.data.width;
  d.height = e.data.height;
  d.skip = e.data.skip;
  d.trim_frames = e.data.trim_frames;
  for (std::size_t i = 0; i < metrics.size(); ++i) {
    const DecisionFunction& f = d.decider->function(i);
    spdlog::info("{}: {}{} at q = {}, {} (eta_success {:.6g}, eta_failure {:.6g}), {}x{}, skip {}",
                 bands_file.string(), combination ? key + ": " : "", metrics[i], quantile,
                 to_string(f.test()), f.thresholds(VideoClass::kSuccess).eta.eta,
                 f.thresholds(VideoClass::kFailure).eta.eta, d.width, d.height, d.skip);
  }
  return d;
}

namespace {

nlohmann::json threshold_json(const ConformalThreshold& t) {
  return t.infinite() ? nlohmann::json() : nlohmann::json(t.eta);
}

nlohmann::json action_json(const std::optional<Action>& action) {
  return action ? nlohmann::json(to_string(*action)) : nlohmann::json();
}

nlohmann::json firing_json(const Firing& f) {
  if (!f.fired()) return nlohmann::json();
  return {{"pair", f.pair}, {"frame", f.frame}, {"time_s", f.seconds}};
}

// A two-sided test's lower tail: the running minima and the lower thresholds. A combination has
// none: its p-value covers both tails.
void add_lower_tail(nlohmann::json& j, const VideoDecision& d) {
  if (d.test == ScoreTest::kOneSided || is_combination_key(d.metric)) return;
  for (const auto& [c, cd] : d.classes) {
    j[class_key("min", c)] = cd.min;
    j[class_key("eta_low", c)] = threshold_json(cd.eta_low);
  }
}

}  // namespace

void write_json_line(std::FILE* out, const nlohmann::json& j) {
  const std::string line = j.dump() + "\n";
  std::fwrite(line.data(), 1, line.size(), out);
  std::fflush(out);
}

nlohmann::json pair_json(const InspectionUpdate& u) {
  const VideoDecision& d = u.decision;
  nlohmann::json j = {{"event", "pair"},     {"pair", u.pair},   {"frame", u.frame},
                      {"time_s", u.seconds}, {"state", u.state}, {"action", action_json(u.action)}};
  for (const auto& [c, cd] : d.classes) {
    j[class_key("score", c)] = u.scores[c];
    j[class_key("max", c)] = cd.score;
    j[class_key("eta", c)] = threshold_json(cd.eta);
    j[class_key("fired", c)] = cd.firing.fired();
  }
  add_lower_tail(j, d);
  if (is_combination_key(d.metric)) {
    nlohmann::json scores = nlohmann::json::object();
    for (const auto& [metric, s] : u.metric_scores) {
      for (const auto& [c, v] : s)
        scores[metric][to_string(c)] = v;
    }
    j["scores"] = scores;
  }
  return j;
}

nlohmann::json gap_json(const StreamGap& gap, std::int64_t frames, double fps) {
  const auto ms = [](double s) { return std::round(s * 1000) / 1000; };
  // Frames at `fps` that the stream sent while no connection stood: one every 1/fps s after the
  // last one that came (those of the reopening are read, late, not lost).
  const double down_s = ms(gap.down_s);
  return {{"event", "gap"},
          {"frames", frames},
          {"seconds", ms(gap.seconds)},
          {"down_s", down_s},
          {"frames_lost", static_cast<std::int64_t>(std::floor(down_s * fps))},
          {"reconnects", gap.reconnects}};
}

nlohmann::json final_json(const InspectionUpdate& u, std::int64_t frames,
                          const cv::Mat& last_frame) {
  const VideoDecision& d = u.decision;
  nlohmann::json j = {{"event", "final"},
                      {"metric", d.metric},
                      {"quantile", d.quantile},
                      {"decision", u.state},
                      {"action", action_json(u.action)},
                      {"undecided", d.undecided},
                      {"decision_at_detection", to_string(d.at_detection)},
                      {"frames", frames},
                      {"pairs", d.pairs},
                      {"detection", firing_json(d.detection)}};
  for (const auto& [c, cd] : d.classes) {
    j[class_key("max", c)] = cd.score;
    j[class_key("eta", c)] = threshold_json(cd.eta);
    j[class_key("p", c)] = cd.p;
    j[class_key("n", c)] = cd.n;
    j[class_key("firing", c)] = firing_json(cd.firing);
  }
  add_lower_tail(j, d);
  // The robot's job is the reading: a success reports it.
  j["reading"] = u.state == "success" && !last_frame.empty()
                     ? gauge_reading_json(reading::read_gauge(last_frame, std::nullopt))
                     : nlohmann::json();
  return j;
}

double LatencyStats::percentile(double q) const {
  if (values_.empty()) return 0;
  std::vector<double> sorted = values_;
  std::sort(sorted.begin(), sorted.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

double LatencyStats::mean() const {
  if (values_.empty()) return 0;
  return std::accumulate(values_.begin(), values_.end(), 0.0) / static_cast<double>(values_.size());
}

std::string LatencyStats::summary() const {
  return fmt::format("p50 {:.1f} ms, p95 {:.1f} ms, p99 {:.1f} ms, max {:.1f} ms (n = {})",
                     percentile(0.50), percentile(0.95), percentile(0.99), percentile(1.0),
                     count());
}

double milliseconds_between(std::chrono::steady_clock::time_point start,
                            std::chrono::steady_clock::time_point end) {
  return std::chrono::duration<double, std::milli>(end - start).count();
}

double milliseconds_since(std::chrono::steady_clock::time_point start) {
  return milliseconds_between(start, std::chrono::steady_clock::now());
}

std::int64_t peak_resident_bytes() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoll(line.substr(6)) * 1024;  // kB
  }
  return 0;
}

nlohmann::json gauge_reading_json(const reading::GaugeReading& r) {
  auto rounded = [](double v, double unit) { return std::round(v / unit) * unit; };
  nlohmann::json j = {{"readable", r.readable},
                      {"reason", reading::to_string(r.refusal)},
                      {"angle_deg", nlohmann::json()},
                      {"value", r.value ? nlohmann::json(*r.value) : nlohmann::json()},
                      {"confidence", rounded(r.confidence, 0.001)},
                      {"contrast", rounded(r.contrast, 0.1)},
                      {"snr", rounded(r.snr, 0.1)}};
  // An angle exists once the needle was looked for (read, or refused on its evidence).
  if (r.refusal == reading::Refusal::kNone || r.refusal == reading::Refusal::kNoNeedle ||
      r.refusal == reading::Refusal::kOffScale)
    j["angle_deg"] = rounded(r.angle_deg, 0.01);
  if (r.refusal != reading::Refusal::kNoDial) {
    j["dial"] = {{"cx", rounded(r.dial.center.x, 0.1)},
                 {"cy", rounded(r.dial.center.y, 0.1)},
                 {"rx", rounded(r.dial.rx, 0.1)},
                 {"ry", rounded(r.dial.ry, 0.1)},
                 {"angle_deg", rounded(r.dial.angle * 180.0 / M_PI, 0.1)}};
    j["view_angle_deg"] = rounded(r.view_angle_deg, 0.1);
  }
  if (r.rim_support) j["rim_support"] = rounded(*r.rim_support, 0.001);
  return j;
}

std::vector<std::pair<const char*, const LatencyStats*>> MonitorStages::named() const {
  return {{"read", &read},
          {"prepare", &prepare},
          {"encode", &encode},
          {"score_success", &score_success},
          {"score_failure", &score_failure},
          {"decide", &decide},
          {"write", &write}};
}

MonitorSummary run_monitor(const DetectorParts& detector, FrameSource& source,
                           const MonitorOptions& options, const MonitorSink& sink) {
  const double fps = options.fps > 0 ? options.fps : source.fps();
  if (!(fps > 0)) {
    throw UsageError(source.name() + ": the source reports no frame rate; give --fps");
  }
  const std::unique_ptr<InspectionEngine> engine = detector.engine(fps);
  const std::int64_t max_frames = detector.source_frames_for(
      options.trim_frames >= 0 ? options.trim_frames : detector.trim_frames);
  MonitorSummary s;
  std::chrono::steady_clock::time_point first;
  cv::Mat last;  // a success reports the gauge reading of the last frame
  while (!stop_signal_received() && (max_frames == 0 || s.frames < max_frames)) {
    const auto asked = std::chrono::steady_clock::now();
    const std::optional<cv::Mat> frame = source.next();
    const auto arrival = std::chrono::steady_clock::now();
    if (!frame) break;
    s.stages.read.add(milliseconds_between(asked, arrival));
    // Too small to hold a dial: named with its source (the engine would refuse it unnamed).
    check_frame_size(*frame, source.name() + ": frame " + std::to_string(s.frames));
    // The engine would resize any frame to the model's size; but a new size mid-stream is
    // another camera mode or another source, not the inspection that began.
    if (!last.empty() && frame->size() != last.size()) {
      throw DataError(fmt::format(
          "{}: frame {} is {}x{}, but the stream began with {}x{} frames; one inspection has one "
          "resolution",
          source.name(), s.frames, frame->cols, frame->rows, last.cols, last.rows));
    }
    if (const std::optional<StreamGap> gap = source.take_gap()) {
      sink(gap_json(*gap, s.frames, fps));
      engine->restart_pairs();
      ++s.gaps;
    }
    last = *frame;
    if (s.frames++ == 0) first = arrival;
    const std::optional<InspectionUpdate> update = engine->push(*frame);
    if (!update) continue;
    const auto decided = std::chrono::steady_clock::now();
    nlohmann::json line = pair_json(*update);
    line["latency_ms"] = milliseconds_since(arrival);
    sink(line);
    const auto written = std::chrono::steady_clock::now();
    s.latency.add(milliseconds_between(arrival, written));
    s.stages.write.add(milliseconds_between(decided, written));
    const PairStageTimes& t = update->stages;
    s.stages.prepare.add(t.prepare);
    s.stages.encode.add(t.encode);
    s.stages.score_success.add(t.score[VideoClass::kSuccess]);
    s.stages.score_failure.add(t.score[VideoClass::kFailure]);
    s.stages.decide.add(t.decide);
    ++s.pairs;
    if (options.until_decision && update->action) break;
  }
  s.interrupted = stop_signal_received();
  if (s.pairs == 0) {
    if (s.interrupted) throw Interrupted(source.name() + ": stopped before the first frame pair");
    throw DataError(fmt::format(
        "{}: the stream ended after {} frames; a decision needs two kept frames (data.skip = {})",
        source.name(), s.frames, detector.skip));
  }
  s.final = final_json(engine->finish(), s.frames, last);
  sink(s.final);
  s.seconds = milliseconds_since(first) / 1e3;
  return s;
}

MonitorSummary run_monitor(const DetectorParts& detector, FrameSource& source,
                           const MonitorOptions& options, std::FILE* out) {
  return run_monitor(detector, source, options,
                     [out](const nlohmann::json& line) { write_json_line(out, line); });
}

}  // namespace wmfc

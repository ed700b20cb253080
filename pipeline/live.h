// What `wmfc monitor`, `wmfc serve` and `wmfc bench monitor` share: the live detector (tokenizer,
// both world models and the decision function, loaded once), the JSON lines and responses they
// print, the monitor loop and latency percentiles. Field lists: docs/runtime.md.
#pragma once

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "calibration/scorer.h"
#include "eval/decision.h"
#include "eval/inspection_engine.h"
#include "pipeline/frame_source.h"
#include "pipeline/inspection.h"
#include "reading/reader.h"

namespace wmfc {

// What a Detector (pipeline/inspection.h) is made of: everything one live classification needs;
// read-only once built, shared by server threads. `wmfc monitor`, `wmfc serve` and the benches
// hold these parts directly; a robot's program holds them through Detector.
struct DetectorParts {
  std::shared_ptr<Tokenizer> tokenizer;
  std::shared_ptr<const PairScorer> success;
  std::shared_ptr<const PairScorer> failure;
  std::shared_ptr<const Decider> decider;  // one metric's decision function or a combination
  int width = 256;  // model resolution (data.resolution of the recorded experiment)
  int height = 144;
  std::int64_t skip = 1;         // data.skip
  std::int64_t trim_frames = 0;  // data.trim_frames: kept frames per trajectory, 0 = all

  // A fresh engine for one inspection whose source runs at `fps` (> 0, UsageError otherwise).
  // Held by pointer: an InspectionEngine refers to its own running decision and must not move.
  std::unique_ptr<InspectionEngine> engine(double fps) const;
  // Source frames to read so that at most `kept` frames are kept (0 = no limit: 0).
  std::int64_t source_frames_for(std::int64_t kept) const;
};

// The live detector of a bands file: the detector it was calibrated for (open_detector, with the
// experiment the bands record) and the decision of options.detector (a metric or a combination;
// empty: the experiment's eval.detector) at options.quantile. DataError naming the file when the
// bands lack a metric or were calibrated with other models; ConfigError for a malformed
// combination; UsageError for a quantile outside (0, 1].
DetectorParts load_detector_parts(const std::filesystem::path& bands_file,
                                  const DetectorOptions& options);

// One JSON object per frame pair (monitor's stdout lines; "event": "pair"). A two-sided test adds
// min_success, min_failure, eta_low_success and eta_low_failure here and in final_json. A
// combination's score_c, max_c and eta_c are −ln p_c and −ln α_c (eval/combination.h), with
// "scores": {metric: {"success": s, "failure": s}} of this pair in each band's units.
nlohmann::json pair_json(const InspectionUpdate& update);
// A stream's dropout (monitor's "event": "gap" line): `frames` source frames came before it; the
// frames lost are estimated from gap.down_s at `fps` (the stream does not number its frames).
nlohmann::json gap_json(const StreamGap& gap, std::int64_t frames, double fps);
// The decision over the whole stream (monitor's last line, serve's /classify response;
// "event": "final"). `frames`: source frames read. A success carries the gauge reading of
// `last_frame` ("reading"; the reader finds the dial itself), anything else "reading": null.
nlohmann::json final_json(const InspectionUpdate& update, std::int64_t frames,
                          const cv::Mat& last_frame);

// A gauge reading (docs/reader.md) as JSON: readable, reason, angle_deg, value, confidence,
// contrast, snr, and the dial used (when one was found).
nlohmann::json gauge_reading_json(const reading::GaugeReading& r);

// Latencies in milliseconds; nearest-rank percentiles. Not thread-safe.
class LatencyStats {
 public:
  void add(double ms) { values_.push_back(ms); }
  std::size_t count() const { return values_.size(); }
  double percentile(double q) const;  // q in [0,1]; 0 when empty
  double mean() const;
  // "p50 12.3 ms, p95 15.0 ms, p99 18.2 ms, max 20.1 ms (n = 99)"
  std::string summary() const;

 private:
  std::vector<double> values_;
};

double milliseconds_between(std::chrono::steady_clock::time_point start,
                            std::chrono::steady_clock::time_point end);
double milliseconds_since(std::chrono::steady_clock::time_point start);

// Peak resident memory of this process (VmHWM of /proc/self/status), bytes; 0 when unknown.
std::int64_t peak_resident_bytes();

struct MonitorOptions {
  double fps = 0;                 // frames per second; 0 = the source's (UsageError when none)
  bool until_decision = false;    // stop at the first pair whose state is not pending
  std::int64_t trim_frames = -1;  // kept frames to classify, 0 = all; -1 = data.trim_frames
};

// The monitor loop's time by stage, ms. `read`: one per source frame (decoding a video file,
// waiting for a camera); it comes before a frame's arrival, so no latency includes it. The others
// are per pair (eval/inspection_engine.h PairStageTimes), `write` the pair line's JSON and its
// flushed write; together they are the latency.
struct MonitorStages {
  LatencyStats read, prepare, encode, score_success, score_failure, decide, write;
  // Every stage with its name, in the loop's order.
  std::vector<std::pair<const char*, const LatencyStats*>> named() const;
};

struct MonitorSummary {
  std::int64_t frames = 0;   // source frames read
  std::int64_t pairs = 0;    // pair lines printed
  std::int64_t gaps = 0;     // gap lines printed (a stream that dropped out and came back)
  double seconds = 0;        // wall time from the first frame to the final line
  bool interrupted = false;  // a stop signal ended the stream
  LatencyStats latency;      // per pair: frame arrival → its line written and flushed
  MonitorStages stages;      // where the time went
  nlohmann::json final;      // the final line
};

// Where the monitor loop's lines go, each as it is made: a pair line ("event": "pair", with
// latency_ms) per frame pair, a gap line ("event": "gap") per reconnect, then the final line.
using MonitorSink = std::function<void(const nlohmann::json& line)>;

// Reads `source` to its end (or the first decision, or a stop signal), giving one pair line per
// frame pair and then the final line to `sink`; a gap line where the source reconnected, after
// which pairs begin afresh (InspectionEngine::restart_pairs). DataError when fewer than two frames were kept,
// and when a frame's size differs from the first frame's (the lines so far stay given);
// Interrupted when a stop signal came before the first pair. Frames are taken in the order they
// arrive at `fps`: source timestamps, repeated or not, are not read. A pair's latency ends when
// `sink` returns.
MonitorSummary run_monitor(const DetectorParts& detector, FrameSource& source,
                           const MonitorOptions& options, const MonitorSink& sink);
// The same with each line written to `out` and flushed (monitor's stdout).
MonitorSummary run_monitor(const DetectorParts& detector, FrameSource& source,
                           const MonitorOptions& options, std::FILE* out);
// Writes `line` and a newline to `out` and flushes it.
void write_json_line(std::FILE* out, const nlohmann::json& line);

}  // namespace wmfc

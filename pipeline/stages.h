// One function per stage of the pipeline, each what one `wmfc` subcommand runs: a typed
// experiment (or the typed request of a stage that needs less) in, a result struct out, which the
// command prints. A stage writes its own artifacts, atomically (DESIGN §6). In a data-parallel job
// (core/distributed.h) every rank runs the stage on its share and rank 0 alone writes the
// artifacts and returns a complete result; elsewhere `complete` is false and the rest is empty.
//
//   stage                 command                  artifacts
//   stage::train_tokenizer  wmfc tokenizer train     tokenizer run folder, tokenizer.checkpoint
//   stage::tokenizer_eval   wmfc tokenizer eval      —
//   stage::encode           wmfc encode              the latent cache
//   stage::train            wmfc train               world-model run folder, predictors.json
//   stage::predictors       wmfc predictors          predictors[_latent][_SPLIT].json
//   stage::calibrate        wmfc calibrate           bands.json
//   stage::eval             wmfc eval                eval.out: per_video.csv, frame_scores.csv,
//                                                    tables, verdict.json
//   stage::monitor          wmfc monitor             — (JSON lines to `out`)
//   stage::ros_node         wmfc ros                 — (JSON lines to `out` and ROS topics)
//   stage::read             wmfc read                — (one reading per frame to `emit`)
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calibration/bands.h"
#include "eval/tables.h"
#include "models/data_options.h"
#include "models/latent_cache.h"
#include "models/tokenizer_factory.h"
#include "pipeline/experiment.h"
#include "pipeline/frame_source.h"
#include "pipeline/live.h"
#include "pipeline/ros_node.h"
#include "pipeline/train.h"
#include "reading/reader.h"
#include "training/predictors.h"

namespace wmfc::stage {

// ---- training ---------------------------------------------------------------------------------

// The native tokenizer trained and exported frozen (pipeline/train.h train_tokenizer).
TokenizerRun train_tokenizer(const Experiment& e, ResumeMode resume, bool overwrite);

// PSNR and SSIM of the frozen tokenizer on the test split (pipeline/train.h tokenizer_quality).
TokenizerQuality tokenizer_eval(const Experiment& e);

struct PredictorsResult {
  bool complete = true;
  PredictorReport report;
  std::filesystem::path file;  // where the report was written
};

struct TrainResult {
  bool complete = true;
  FitResult fit;
  PredictorsResult predictors;  // of the validation pairs, in train.out/predictors.json
};

// The world model of class train.class trained in train.out, then its predictor report on the
// validation pairs of both classes written beside it.
TrainResult train(const Experiment& e, ResumeMode resume, bool overwrite);

// The predictor report of train.out's best.pt on `split`'s pairs (never test), written to
// train.out/predictors[_latent][_SPLIT].json (no _SPLIT for val). `latent_only`: nothing decoded.
PredictorsResult predictors(const Experiment& e, Split split, bool latent_only);

// ---- encoding ---------------------------------------------------------------------------------

// What `encode` reads of a config: the data, cache and tokenizer sections only (an experiment
// config also carries train, loss, …, which belong to other stages).
struct EncodeSetup {
  DataOptions data;
  CacheOptions cache;
  TokenizerOptions tokenizer;
};
// Loads `file` with `overrides`; unknown keys inside the three sections are errors.
EncodeSetup load_encode_setup(const std::filesystem::path& file,
                              const std::vector<std::string>& overrides);

struct EncodeResult {
  bool complete = true;
  std::size_t videos = 0;
  CacheStats stats;  // a data-parallel job's: summed over ranks, seconds of the slowest
  std::filesystem::path cache_dir;
  std::string tokenizer_backend, tokenizer_hash;
};

// Every video of data.manifest encoded into the latent cache (hits skipped, stale files rebuilt).
EncodeResult encode(const EncodeSetup& setup);

// ---- calibration and evaluation ----------------------------------------------------------------

struct CalibrateResult {
  bool complete = true;
  Bands bands;  // as written to calibration.bands
  double seconds = 0;
};

// The conformal bands of both world models on the calibration split (pipeline/calibrate.h),
// `workers` videos at once (0 = one per thread), written to e.calibration.bands.
CalibrateResult calibrate(const Experiment& e, int workers);

struct EvalResult {
  bool complete = true;
  EvalReport report;
  std::filesystem::path out;  // eval.out, where every file went
  double seconds = 0;
};

// Every test video decided by the detector that calibration.bands holds (open_detector), per
// metric and level of e.eval.options, `workers` at once; writes config.resolved.yaml,
// per_video.csv, frame_scores.csv, the tables (eval/report.h) and verdict.json (eval.detector's
// decision, eval/summary.h) into eval.out. UsageError, before any model loads, when
// eval.detection_quantile is not among the evaluated levels; ConfigError when eval.detector is
// not an evaluated metric; DataError when eval.ceiling is not a ceiling result.
EvalResult eval(Experiment e, int workers);

// ---- live ---------------------------------------------------------------------------------------

struct MonitorRequest {
  std::filesystem::path bands;
  DetectorOptions detector;  // metric and level
  std::string source;        // open_frame_source's spec
  RawFrameFormat raw;        // for "-" (stdin)
  FrameSourceOptions source_options;
  MonitorOptions options;
};

struct MonitorResult {
  std::string source;  // the source as named in messages
  MonitorSummary summary;
};

// The source opened, the detector of the bands loaded, and the monitor loop run to its end
// (run_monitor): a JSON line per frame pair, then the final line, to `out`.
MonitorResult monitor(const MonitorRequest& request, std::FILE* out);

struct RosNodeRequest {
  std::filesystem::path bands;
  DetectorOptions detector;  // metric and level
  RosNodeOptions node;       // topics, fps, when the inspection ends
};

// The detector of the bands loaded and the ROS node run until the inspection ends
// (run_ros_node): the lines to `out` and to the node's topics. In a build without ROS support,
// UsageError before any model is loaded.
MonitorSummary ros_node(const RosNodeRequest& request, std::FILE* out);

struct ReadRequest {
  std::string source;  // a photo, or open_frame_source's spec
  RawFrameFormat raw;
  std::string topic;                     // a ROS bag's image topic; empty = the bag's only one
  std::optional<reading::Ellipse> dial;  // unset: the reader finds it in each frame
  std::optional<reading::GaugeScale> scale;
  reading::ReaderOptions reader;
  int last = 0;  // only the last N frames (0 = every frame, as it is read)
};

// The gauge reader on every frame of the source: emit(frame index, reading) in frame order.
// DataError when the source holds no frame or a photo cannot be decoded.
void read(const ReadRequest& request,
          const std::function<void(std::int64_t frame, const reading::GaugeReading&)>& emit);

}  // namespace wmfc::stage

#include "pipeline/stages.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <optional>

#include "core/artifacts.h"
#include "core/config.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/manifest.h"
#include "eval/combination.h"
#include "eval/report.h"
#include "eval/report_html.h"
#include "eval/summary.h"
#include "pipeline/calibrate.h"
#include "pipeline/detector.h"
#include "pipeline/evaluate.h"
#include "pipeline/shard.h"

namespace wmfc::stage {
namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string levels_text(const std::vector<double>& quantiles) {
  std::string out;
  for (double q : quantiles)
    out += (out.empty() ? "" : ", ") + fmt::format("{}", q);
  return out;
}

// The level of the detection-time table (eval/tables.h detection_quantile); UsageError when the
// configured one is not evaluated. With one level evaluated the table is at that level.
double checked_detection_quantile(const EvalOptions& options) {
  const std::optional<double> q = detection_quantile(options.tables, options.quantiles);
  const std::optional<double>& configured = options.tables.detection_quantile;
  if (!q) {
    throw UsageError(fmt::format(
        "eval.detection_quantile = {} is not among the evaluated levels ({}): add it to "
        "--quantile or eval.quantiles, or set --set eval.detection_quantile=<one of them>",
        *configured, levels_text(options.quantiles)));
  }
  if (configured && std::fabs(*configured - *q) > 1e-9) {
    spdlog::info(
        "detection-time table at q={}, the only level evaluated (eval.detection_quantile "
        "= {})",
        *q, *configured);
  }
  return *q;
}

// The configured metrics; each must have a band for both models.
std::vector<std::string> evaluated_metrics(const Experiment& e, const Bands& bands) {
  for (const auto& metric : e.calibration.options.metrics) {
    bands.band(VideoClass::kSuccess, metric);
    bands.band(VideoClass::kFailure, metric);
  }
  return e.calibration.options.metrics;
}

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return fs::is_regular_file(p) &&
         (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif" ||
          ext == ".tiff" || ext == ".webp");
}

}  // namespace

TokenizerRun train_tokenizer(const Experiment& e, ResumeMode resume, bool overwrite) {
  return wmfc::train_tokenizer(e, resume, overwrite);
}

TokenizerQuality tokenizer_eval(const Experiment& e) {
  return tokenizer_quality(e);
}

TrainResult train(const Experiment& e, ResumeMode resume, bool overwrite) {
  TrainResult r;
  r.fit = train_world_model(e, resume, overwrite);
  r.complete = is_main_process();
  if (!r.complete) return r;  // a data-parallel job reports once, from rank 0
  r.predictors.report = predictor_report(e, r.fit.best_path, Split::kVal, /*with_loss=*/true);
  r.predictors.file = e.train.out / "predictors.json";
  write_predictor_report(r.predictors.file, r.predictors.report);
  return r;
}

PredictorsResult predictors(const Experiment& e, Split split, bool latent_only) {
  PredictorsResult r;
  const std::string stem = latent_only ? "predictors_latent" : "predictors";
  r.file = e.train.out /
           (split == Split::kVal ? stem + ".json" : stem + "_" + to_string(split) + ".json");
  r.report = predictor_report(e, best_checkpoint(e.train.out), split, !latent_only);
  write_predictor_report(r.file, r.report);
  return r;
}

EncodeSetup load_encode_setup(const fs::path& file, const std::vector<std::string>& overrides) {
  const Config config = Config::load(file.string(), overrides);
  const Section root = config.root();
  EncodeSetup s;
  s.data = data_options_from(root.child("data"));
  s.cache = cache_options_from(root.child("cache"));
  s.tokenizer = tokenizer_options_from(root.child("tokenizer"));
  for (const char* section : {"data", "cache", "tokenizer"})
    root.child(section).reject_unknown();
  return s;
}

EncodeResult encode(const EncodeSetup& s) {
  const Manifest manifest = load_manifest(s.data.manifest);
  LatentCache cache(s.cache, load_tokenizer(s.tokenizer), s.data.read_options());
  std::vector<const ManifestEntry*> entries;
  for (const auto& video : manifest.videos)
    entries.push_back(&video);
  spdlog::info("encoding {} videos of {} at {}x{} (skip {}, trim {}) into {}", entries.size(),
               manifest.file.string(), s.data.width, s.data.height, s.data.skip, s.data.trim_frames,
               s.cache.dir.string());
  EncodeResult r;
  r.videos = entries.size();
  r.cache_dir = s.cache.dir;
  r.tokenizer_backend = cache.tokenizer().backend();
  r.tokenizer_hash = cache.tokenizer().content_hash();
  const auto group = default_group();
  if (!group) {
    r.stats = cache.ensure(entries);
    return r;
  }
  // Data parallel: each rank encodes its share (videos_of_rank); rank 0 adds up what they did.
  std::vector<const ManifestEntry*> mine;
  for (const std::size_t i : videos_of_rank(entries.size()))
    mine.push_back(entries[i]);
  const CacheStats own = cache.ensure(mine);
  const auto all = group->gather_strings(nlohmann::json{
      {"hits", own.hits},
      {"misses", own.misses},
      {"rebuilt", own.rebuilt},
      {"frames", own.frames_encoded},
      {"seconds", own.encode_seconds}}.dump());
  r.complete = group->is_main();
  if (!r.complete) return r;
  for (const auto& text : all) {
    const auto rank = nlohmann::json::parse(text);
    r.stats.hits += rank.at("hits").get<std::int64_t>();
    r.stats.misses += rank.at("misses").get<std::int64_t>();
    r.stats.rebuilt += rank.at("rebuilt").get<std::int64_t>();
    r.stats.frames_encoded += rank.at("frames").get<std::int64_t>();
    // The ranks encode side by side: the job took as long as the slowest.
    r.stats.encode_seconds = std::max(r.stats.encode_seconds, rank.at("seconds").get<double>());
  }
  return r;
}

CalibrateResult calibrate(const Experiment& e, int workers) {
  const auto start = std::chrono::steady_clock::now();
  const CalibrationOptions& c = e.calibration.options;
  const Manifest manifest = load_manifest(e.data.manifest);
  DetectorModels models = load_detector_models(e, c.metrics);
  LatentCache cache(e.cache, models.tokenizer, e.data.read_options());
  CalibrateResult r;
  r.bands = wmfc::calibrate(e, models, manifest, cache, workers);
  r.complete = is_main_process();
  if (!r.complete) return r;  // data parallel: rank 0 writes and reports
  write_bands(r.bands, e.calibration.bands);
  log_threshold_notes(r.bands, c.metrics, r.bands.quantiles);
  r.seconds = seconds_since(start);
  return r;
}

EvalResult eval(Experiment e, int workers) {
  const auto start = std::chrono::steady_clock::now();
  EvalOptions& options = e.eval.options;
  // Every option is checked before the models load and any video is scored.
  options.tables.detection_quantile = checked_detection_quantile(options);
  const Bands bands = read_bands(e.calibration.bands);
  const std::vector<std::string> metrics = evaluated_metrics(e, bands);
  const auto evaluated = [&](const std::string& metric) {
    return std::find(metrics.begin(), metrics.end(), metric) != metrics.end();
  };
  for (const Combination& combination : options.combinations) {
    for (const std::string& metric : combination.metrics) {
      if (evaluated(metric)) continue;
      throw ConfigError(fmt::format(
          "eval.combinations: '{}' combines '{}', which is not among the evaluated metrics ({}); "
          "calibrate that metric or leave it out",
          combination.key(), metric, fmt::join(metrics, ", ")));
    }
  }
  // A combination named by eval.detector is among eval.combinations (eval_options_from).
  if (!is_combination_key(options.detector) && !evaluated(options.detector)) {
    throw ConfigError(fmt::format(
        "eval.detector: '{}' is not among the evaluated metrics ({}); set eval.detector to one "
        "of them or calibrate that metric",
        options.detector, fmt::join(metrics, ", ")));
  }
  const std::optional<Ceiling> ceiling =
      options.ceiling ? std::optional<Ceiling>(read_ceiling(*options.ceiling)) : std::nullopt;
  log_threshold_notes(bands, metrics, options.quantiles);
  const DetectorModels models = open_detector(bands, metrics, e);

  const Manifest manifest = load_manifest(e.data.manifest);
  LatentCache cache(e.cache, models.tokenizer, e.data.read_options());
  const EvaluationRows rows = evaluate(e, bands, models, metrics, manifest, cache, workers);
  EvalResult r;
  r.complete = is_main_process();
  if (!r.complete) return r;  // data parallel: rank 0 writes and reports

  r.out = e.eval.out;
  fs::create_directories(r.out);
  atomic_write_text(r.out / "config.resolved.yaml", e.config.resolved_yaml());
  write_per_video_csv(r.out / "per_video.csv", rows.decisions);
  write_frame_scores_csv(r.out / "frame_scores.csv", rows.frames);
  r.report = build_report(rows.decisions, options.tables);
  write_report(r.report, r.out);
  write_report_html(r.report, rows.decisions, rows.frames, r.out);
  // A combination's metrics were calibrated together, so their bands have one shape.
  std::string band_metric = options.detector;
  for (const Combination& combination : options.combinations) {
    if (combination.key() == options.detector) band_metric = combination.metrics.front();
  }
  const MetricBand& band = bands.band(VideoClass::kSuccess, band_metric);
  const nlohmann::ordered_json verdict =
      verdict_json(r.report, options.detector, to_string(band.shape()), ceiling, band.window,
                   to_string(band.statistic), to_string(band.reference));
  atomic_write_text(r.out / "verdict.json", verdict.dump(1) + "\n");
  r.seconds = seconds_since(start);
  return r;
}

MonitorResult monitor(const MonitorRequest& request, std::FILE* out) {
  const std::unique_ptr<FrameSource> source =
      open_frame_source(request.source, request.raw, request.source_options);
  const DetectorParts detector = load_detector_parts(request.bands, request.detector);
  MonitorResult r;
  r.source = source->name();
  r.summary = run_monitor(detector, *source, request.options, out);
  return r;
}

MonitorSummary ros_node(const RosNodeRequest& request, std::FILE* out) {
  check_ros_node_support();
  const DetectorParts detector = load_detector_parts(request.bands, request.detector);
  return run_ros_node(detector, request.node, out);
}

void read(const ReadRequest& request,
          const std::function<void(std::int64_t frame, const reading::GaugeReading&)>& emit) {
  const auto read_one = [&](std::int64_t index, const cv::Mat& frame) {
    check_frame_size(frame, request.source + ": frame " + std::to_string(index));
    emit(index, reading::read_gauge(frame, request.dial, request.reader, request.scale));
  };
  if (is_image_file(request.source)) {
    read_one(0, read_image(request.source));
    return;
  }
  FrameSourceOptions source_options;
  source_options.topic = request.topic;
  const std::unique_ptr<FrameSource> source =
      open_frame_source(request.source, request.raw, source_options);
  std::deque<std::pair<std::int64_t, cv::Mat>> kept;
  std::int64_t index = 0;
  for (auto frame = source->next(); frame; frame = source->next(), ++index) {
    if (request.last == 0) {
      read_one(index, *frame);
      continue;
    }
    kept.emplace_back(index, std::move(*frame));
    if (static_cast<int>(kept.size()) > request.last) kept.pop_front();
  }
  if (index == 0) throw DataError(source->name() + ": no frames");
  for (const auto& [i, frame] : kept)
    read_one(i, frame);
}

}  // namespace wmfc::stage

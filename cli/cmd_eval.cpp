// `wmfc eval --config experiments/paper.yaml [--quantile 0.9 …]`: scores every test video with
// both world models, applies the hybrid decision per metric and quantile, and writes the
// per-video results, the per-pair scores and the paper's tables into eval.out; prints the tables.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/artifacts.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "pipeline/evaluate.h"
#include "eval/report.h"
#include "eval/summary.h"

namespace wmfc::cli {
namespace fs = std::filesystem;

namespace {

// The configured metrics; each must have a band for both models.
std::vector<std::string> evaluated_metrics(const Experiment& e, const Bands& bands) {
  for (const auto& metric : e.calibration.options.metrics) {
    bands.band(VideoClass::kSuccess, metric);
    bands.band(VideoClass::kFailure, metric);
  }
  return e.calibration.options.metrics;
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

}  // namespace

void add_eval_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static std::vector<double> quantiles;
  static int workers = 0;
  CLI::App* command = registry.add(
      app, "eval", "classify the test videos and write the accuracy and detection-time tables", [] {
        const auto start = std::chrono::steady_clock::now();
        Experiment e = load_experiment(config_path, overrides);
        make_paths_absolute(e);
        EvalOptions& options = e.eval.options;
        if (!quantiles.empty()) {
          options.quantiles = checked_quantiles(
              quantiles, [](const std::string& m) { throw UsageError("--quantile: " + m); });
        }
        // Every option is checked before the models load and any video is scored.
        options.tables.detection_quantile = checked_detection_quantile(options);
        const Bands bands = read_bands(e.calibration.bands);
        const std::vector<std::string> metrics = evaluated_metrics(e, bands);
        log_threshold_notes(bands, metrics, options.quantiles);
        DetectorModels models = load_detector_models(e, metrics);
        check_provenance(bands, models.provenance);
        attach_statistics(models, bands);

        const Manifest manifest = load_manifest(e.data.manifest);
        LatentCache cache(e.cache, models.tokenizer, e.data.read_options());
        const EvaluationRows rows = evaluate(e, bands, models, metrics, manifest, cache, workers);
        if (!is_main_process()) return;  // data parallel: rank 0 writes and reports

        const fs::path& out = e.eval.out;
        fs::create_directories(out);
        atomic_write_text(out / "config.resolved.yaml", e.config.resolved_yaml());
        write_per_video_csv(out / "per_video.csv", rows.decisions);
        write_frame_scores_csv(out / "frame_scores.csv", rows.frames);
        const EvalReport report = build_report(rows.decisions, options.tables);
        write_report(report, out);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::printf("%s", report_markdown(report).c_str());
        std::printf("\nwrote %s (per_video.csv, frame_scores.csv, tables; %.1f s)\n\n%s",
                    out.string().c_str(), seconds, verdict_markdown(report, out).c_str());
      });
  add_experiment_options(command, config_path, overrides);
  command->add_option("--quantile", quantiles,
                      "levels q to evaluate (repeatable; default: eval.quantiles)");
  add_workers_option(command, workers);
}

}  // namespace wmfc::cli

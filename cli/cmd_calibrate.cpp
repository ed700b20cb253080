// `wmfc calibrate --config experiments/paper.yaml`: fits each model's latent and frame statistics
// on its own training split, scores the success calibration set with the success model and the
// failure calibration set with the failure model, and writes the conformal bands (bands.json).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "calibration/scores.h"
#include "cli/commands.h"
#include "cli/options.h"
#include "core/distributed.h"
#include "pipeline/calibrate.h"

namespace wmfc::cli {
namespace {

// Per metric and model: n and, per quantile, η under the band's decision rule and, when that is
// not the conformal rule, the conformal η (the coverage table's) beside it; [η_lo, η_hi] for a
// two-sided test.
std::string thresholds_table(const Bands& bands, QuantileMethod method) {
  const bool both = method != QuantileMethod::kConformal;
  std::string out = "| Metric | Model | n |";
  std::string rule = "|---|---|---:|";
  for (double q : bands.quantiles) {
    out += fmt::format(" η@{:.2f} |", q) + (both ? fmt::format(" CP η@{:.2f} |", q) : "");
    rule += both ? "---:|---:|" : "---:|";
  }
  out += "\n" + rule + "\n";
  std::vector<std::string> metrics;
  for (const auto& entry : bands.success.metrics)
    metrics.push_back(entry.first);
  std::sort(metrics.begin(), metrics.end(),
            [](const auto& a, const auto& b) { return metric_order(a) < metric_order(b); });
  for (const auto& metric : metrics) {
    for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
      const MetricBand& band = bands.band(c, metric);
      out += fmt::format("| {} | {} | {} |", metric_label(metric), to_string(c), band.n());
      // One-sided: η; two-sided: [η_lo, η_hi].
      const auto cell = [&](double q, QuantileMethod rule) {
        const double upper = band.threshold(q, rule).eta;
        if (band.test == ScoreTest::kOneSided) return fmt::format(" {:.6g} |", upper);
        return fmt::format(" [{:.6g}, {:.6g}] |", band.lower_threshold(q, rule).eta, upper);
      };
      for (double q : bands.quantiles) {
        out += cell(q, method);
        if (both) out += cell(q, QuantileMethod::kConformal);
      }
      out += "\n";
    }
  }
  return out + fmt::format("η: {} rule (the detectors'){}\n", to_string(method),
                           both ? "; CP η: the finite-sample conformal rule (coverage table)" : "");
}

}  // namespace

void add_calibrate_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static int workers = 0;
  CLI::App* command = registry.add(
      app, "calibrate", "score the calibration sets and write the conformal bands (bands.json)",
      [] {
        const auto start = std::chrono::steady_clock::now();
        Experiment e = load_experiment(config_path, overrides);
        make_paths_absolute(e);
        const CalibrationOptions& c = e.calibration.options;
        const Manifest manifest = load_manifest(e.data.manifest);
        DetectorModels models = load_detector_models(e, c.metrics);
        LatentCache cache(e.cache, models.tokenizer, e.data.read_options());

        const Bands bands = calibrate(e, models, manifest, cache, workers);
        if (!is_main_process()) return;  // data parallel: rank 0 writes and reports
        write_bands(bands, e.calibration.bands);
        log_threshold_notes(bands, c.metrics, bands.quantiles);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::printf("%s", thresholds_table(bands, c.quantile_method).c_str());
        std::printf("wrote %s (%.1f s)\n", e.calibration.bands.string().c_str(), seconds);
      });
  add_experiment_options(command, config_path, overrides);
  add_workers_option(command, workers);
}

}  // namespace wmfc::cli

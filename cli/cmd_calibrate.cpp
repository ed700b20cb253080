// `wmfc calibrate --config experiments/paper.yaml`: fits each model's latent and frame statistics
// on its own training split, scores the success calibration set with the success model and the
// failure calibration set with the failure model, and writes the conformal bands (bands.json;
// stage::calibrate). Prints the thresholds.
#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "eval/bands_table.h"
#include "pipeline/stages.h"

namespace wmfc::cli {

void add_calibrate_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static int workers = 0;
  CLI::App* command = registry.add(
      app, "calibrate", "score the calibration sets and write the conformal bands (bands.json)",
      [] {
        Experiment e = load_experiment(config_path, overrides);
        make_paths_absolute(e);
        const stage::CalibrateResult r = stage::calibrate(e, workers);
        if (!r.complete) return;
        std::printf(
            "%s",
            bands_thresholds_markdown(r.bands, e.calibration.options.quantile_method).c_str());
        std::printf("wrote %s (%.1f s)\n", e.calibration.bands.string().c_str(), r.seconds);
      },
      kDataParallel);
  add_experiment_options(command, config_path, overrides);
  add_workers_option(command, workers);
}

}  // namespace wmfc::cli

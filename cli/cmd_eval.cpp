// `wmfc eval --config experiments/paper.yaml [--quantile 0.9 …]`: scores every test video with
// both world models, applies the hybrid decision per metric and quantile, and writes the
// per-video results, the per-pair scores and the paper's tables into eval.out (stage::eval);
// prints the tables and the verdict.
#include <cstdio>

#include "cli/commands.h"
#include "cli/options.h"
#include "core/errors.h"
#include "eval/report.h"
#include "eval/summary.h"
#include "pipeline/stages.h"

namespace wmfc::cli {

void add_eval_command(CLI::App& app, Registry& registry) {
  static std::string config_path;
  static std::vector<std::string> overrides;
  static std::vector<double> quantiles;
  static int workers = 0;
  CLI::App* command = registry.add(
      app, "eval", "classify the test videos and write the accuracy and detection-time tables",
      [] {
        Experiment e = load_experiment(config_path, overrides);
        make_paths_absolute(e);
        if (!quantiles.empty()) {
          e.eval.options.quantiles = checked_quantiles(
              quantiles, [](const std::string& m) { throw UsageError("--quantile: " + m); });
        }
        const stage::EvalResult r = stage::eval(std::move(e), workers);
        if (!r.complete) return;
        std::printf("%s", report_markdown(r.report).c_str());
        std::printf("\nwrote %s (per_video.csv, frame_scores.csv, tables; %.1f s)\n\n%s",
                    r.out.string().c_str(), r.seconds, verdict_markdown(r.report, r.out).c_str());
      },
      kDataParallel);
  add_experiment_options(command, config_path, overrides);
  command->add_option("--quantile", quantiles,
                      "levels q to evaluate (repeatable; default: eval.quantiles)");
  add_workers_option(command, workers);
}

}  // namespace wmfc::cli

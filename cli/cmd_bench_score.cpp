// `wmfc bench score`: PairScorer::score_video of one synthetic video, pairs/s (bench/score.h).
#include <cstdio>
#include <string>

#include "bench/score.h"
#include "cli/bench_options.h"
#include "cli/commands.h"
#include "pipeline/experiment.h"

namespace wmfc::cli {
namespace {

struct ScoreBenchArgs {
  FrameBenchArgs frame;
  int frames = 100;
};

void run_bench_score(const ScoreBenchArgs& args) {
  bench::ScoreBenchOptions options;
  check_overrides_have_config(args.frame.config_path, args.frame.overrides);
  if (!args.frame.config_path.empty()) {
    const Experiment e = load_experiment(args.frame.config_path, args.frame.overrides);
    options.world_model = e.world_model;
    options.loss = e.loss;
    options.tokenizer = e.tokenizer.native;
    options.metrics = e.calibration.options.metrics;
    options.latent_std_window = e.calibration.options.latent_std_window;
    options.pca_dims = e.calibration.options.statistics.pca_dims;
  }
  options.resolution = frame_size(args.frame.resolution, "--resolution");
  options.batch = args.frame.batch;
  options.repeats = args.frame.repeats;
  options.frames = args.frames;
  const bench::ScoreBenchResult r = bench::bench_score(options);

  std::string metrics;
  for (const std::string& key : r.metrics)
    metrics += (metrics.empty() ? "" : ", ") + key;
  std::printf(
      "wmfc bench score: %d threads, one %d-frame video at %lldx%lld, batches of %d pairs, "
      "best of %d timed runs\n",
      r.threads, args.frames, static_cast<long long>(options.resolution.width),
      static_cast<long long>(options.resolution.height), args.frame.batch, args.frame.repeats);
  std::printf("metrics (%zu): %s\n", r.metrics.size(), metrics.c_str());
  std::printf("score_video  %lld pairs  %9.1f ms  %7.2f pairs/s  (median %7.2f; cpu %9.1f ms)\n",
              static_cast<long long>(r.pairs), r.video.best_ms, r.pairs_per_second,
              r.median_pairs_per_second, r.video.cpu_ms);
}

}  // namespace

void add_bench_score_command(CLI::App& app, Registry& registry) {
  static ScoreBenchArgs args;
  args.frame.repeats = 3;
  CLI::App* score = registry.add(*bench_command(app, registry), "score",
                                 "per-pair scoring of one video (calibrate, eval), pairs/s",
                                 [] { run_bench_score(args); });
  add_frame_bench_options(score, args.frame,
                          "experiment config (architectures, loss, calibration metrics; default: "
                          "built-in defaults)",
                          "frame pairs per batch", "timed calls");
  score->add_option("--frames", args.frames, "frames of the synthetic video")
      ->check(CLI::Range(2, 100000));
}

}  // namespace wmfc::cli

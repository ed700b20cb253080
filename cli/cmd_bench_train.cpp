// `wmfc bench train`: one world-model training step split into its parts, with pairs/s
// (bench/train.h).
#include <cstdio>
#include <string>

#include "bench/train.h"
#include "cli/bench_options.h"
#include "cli/commands.h"
#include "pipeline/experiment.h"

namespace wmfc::cli {
namespace {

void run_bench_train(const FrameBenchArgs& args) {
  bench::TrainBenchOptions options;
  check_overrides_have_config(args.config_path, args.overrides);
  if (!args.config_path.empty()) {
    const Experiment e = load_experiment(args.config_path, args.overrides);
    options.world_model = e.world_model;
    options.loss = e.loss;
    options.tokenizer = e.tokenizer;
    options.lr = e.train.trainer.lr();
    options.weight_decay = e.train.trainer.weight_decay();
  }
  options.resolution = frame_size(args.resolution, "--resolution");
  options.batch = args.batch;
  options.repeats = args.repeats;
  const bench::TrainBenchResult r = bench::bench_train(options);

  std::printf("wmfc bench train: %d threads, batch %d at %lldx%lld, median of %d steps\n",
              r.threads, args.batch, static_cast<long long>(options.resolution.width),
              static_cast<long long>(options.resolution.height), args.repeats);
  std::printf("%s\nloss: %s\n", r.tokenizer_description.c_str(), r.loss.c_str());
  std::printf("  %-52s %9s %7s\n", "part", "ms", "share");
  for (const bench::TrainStepPart& part : r.parts) {
    std::printf("  %-52s %9.1f %6.1f%%\n", part.name.c_str(), part.median_ms,
                100.0 * part.median_ms / r.step_ms);
  }
  std::printf(
      "    of the loss forward, measured alone: rec + cross + centre + latent %.1f ms, "
      "perceptual (%s) %.1f ms\n",
      r.pixel_terms_ms, r.perceptual_name.c_str(), r.perceptual_ms);
  std::printf("  %-52s %9.1f          %.1f pairs/s\n", "training step", r.step_ms,
              r.pairs_per_second);
}

}  // namespace

void add_bench_train_command(CLI::App& app, Registry& registry) {
  static FrameBenchArgs args;
  CLI::App* train = registry.add(*bench_command(app, registry), "train",
                                 "one world-model training step split into its parts, pairs/s",
                                 [] { run_bench_train(args); });
  add_frame_bench_options(train, args,
                          "experiment config (architectures, loss, lr; default: built-in defaults)",
                          "frame pairs per step", "timed steps");
}

}  // namespace wmfc::cli

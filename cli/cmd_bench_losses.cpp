// `wmfc bench losses`: forward+backward time of the composite training loss per part
// (bench/losses.h), on synthetic frames, without the decoder.
#include <cstdio>
#include <string>

#include "bench/losses.h"
#include "cli/bench_options.h"
#include "cli/commands.h"
#include "cli/options.h"
#include "core/config.h"

namespace wmfc::cli {
namespace {

void print_loss_timing(const std::string& what, const bench::Timing& t) {
  std::printf("  %-44s %8.1f (%8.1f) ms   cpu %8.1f ms\n", what.c_str(), t.best_ms, t.median_ms,
              t.cpu_ms);
}

void run_bench_losses(const FrameBenchArgs& args) {
  bench::LossesBenchOptions options;
  check_overrides_have_config(args.config_path, args.overrides);
  if (!args.config_path.empty()) {
    read_config_sections(args.config_path, args.overrides, {"loss", "tokenizer"},
                         [&](const Section& root) {
                           options.loss = loss_options_from(root.child("loss"));
                           options.tokenizer = tokenizer_options_from(root.child("tokenizer"));
                         });
  }
  options.resolution = frame_size(args.resolution, "--resolution");
  options.batch = args.batch;
  options.repeats = args.repeats;
  const bench::LossesBenchResult r = bench::bench_losses(options);

  std::printf("wmfc bench losses: %d threads, batch %d at %lldx%lld, best (median) of %d runs\n",
              r.threads, args.batch, static_cast<long long>(options.resolution.width),
              static_cast<long long>(options.resolution.height), args.repeats);
  std::printf("loss: %s\n", r.loss.c_str());
  print_loss_timing("rec + cross + centre + latent, fwd+bwd", r.pixel_terms);
  if (r.perceptual)
    print_loss_timing("perceptual " + r.perceptual_name + ", fwd+bwd", *r.perceptual);
  print_loss_timing("composite, every term, fwd+bwd", r.composite);
  print_loss_timing("composite per sample (training_loss score), fwd", r.composite_per_sample);
}

}  // namespace

void add_bench_losses_command(CLI::App& app, Registry& registry) {
  static FrameBenchArgs args;
  CLI::App* losses =
      registry.add(*bench_command(app, registry), "losses",
                   "composite training loss forward+backward ms per part (no decoder)",
                   [] { run_bench_losses(args); });
  add_frame_bench_options(losses, args,
                          "config whose loss and tokenizer sections give the weights, perceptual "
                          "backend and tokenizer architecture (default: built-in defaults)",
                          "frame pairs per call", "timed runs per measurement");
}

}  // namespace wmfc::cli

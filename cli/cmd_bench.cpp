// `wmfc bench <what>`: micro-benchmarks on this machine (bench/), results on stdout.
//   wmfc bench models   tokenizer encode/decode frames/s and world-model forward+backward ms
// Other folders add their own child (`bench losses`, `bench train`) through bench_command().
#include <cstdio>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "bench/models.h"
#include "cli/bench_options.h"
#include "cli/commands.h"
#include "cli/options.h"
#include "core/config.h"

namespace wmfc::cli {
namespace {

struct ModelsBenchArgs {
  std::string config_path;
  std::vector<std::string> overrides;
  std::vector<std::string> resolutions{"256x144", "512x288"};
  int batch = 32;
  int repeats = 5;
};

void run_bench_models(const ModelsBenchArgs& args) {
  bench::ModelsBenchOptions options;
  options.world_model =
      WorldModelOptions().latent_channels(options.tokenizer.native.latent_channels());
  check_overrides_have_config(args.config_path, args.overrides);
  if (!args.config_path.empty()) {
    read_config_sections(
        args.config_path, args.overrides, {"tokenizer", "world_model"}, [&](const Section& root) {
          options.tokenizer = tokenizer_options_from(root.child("tokenizer"));
          options.world_model = world_model_options_from(
              root.child("world_model"), tokenizer_latent_channels(options.tokenizer));
        });
  }
  options.resolutions.clear();
  for (const auto& text : args.resolutions)
    options.resolutions.push_back(frame_size(text, "--resolutions"));
  options.batch = args.batch;
  options.repeats = args.repeats;
  const bench::ModelsBenchResult r = bench::bench_models(options);

  std::printf(
      "wmfc bench models: %d threads, batch %d, best of %d timed runs (median; median "
      "process CPU time)\n",
      r.threads, args.batch, args.repeats);
  std::printf(
      "gemm 2048x2048: %.1f GFLOP/s float32, %.1f bfloat16 (BLAS); as a 1x1 convolution %.1f "
      "float32, %.1f bfloat16 (oneDNN)\n",
      r.gemm_gflops, r.gemm_bfloat16_gflops, r.conv_gemm_gflops, r.conv_gemm_bfloat16_gflops);
  std::printf("%s, %.2f M parameters\n", r.tokenizer_description.c_str(),
              r.tokenizer_parameters / 1e6);
  for (std::size_t i = 0; i < r.tokenizer.size(); ++i) {
    const bench::TokenizerTiming& t = r.tokenizer[i];
    for (const auto& [what, timing, gflop, peak] :
         {std::tuple{"encode         ", t.encode, t.encode_gflop, t.encode_peak_bytes},
          std::tuple{"decode         ", t.decode, t.decode_gflop, t.decode_peak_bytes},
          std::tuple{"decode bfloat16", t.decode_bfloat16, t.decode_gflop, std::int64_t{0}}}) {
      std::printf("  %s %9s  %7.1f frames/s  (median %7.1f; %8.1f ms/batch, cpu %8.1f ms)", what,
                  args.resolutions[i].c_str(), args.batch * 1e3 / timing.best_ms,
                  args.batch * 1e3 / timing.median_ms, timing.best_ms, timing.cpu_ms);
      if (gflop > 0) {
        std::printf("  %.1f GFLOP/frame, %.1f GFLOP/s", gflop,
                    gflop * args.batch * 1e3 / timing.best_ms);
      }
      if (peak > 0) std::printf("  peak %.0f MiB", peak / 1048576.0);
      std::printf("\n");
    }
  }

  std::printf("%s, %.2f M parameters\n", to_string(options.world_model).c_str(),
              r.world_model_parameters / 1e6);
  for (std::size_t i = 0; i < r.world_model.size(); ++i) {
    const bench::WorldModelTiming& t = r.world_model[i];
    const std::string latent_text =
        "[" + std::to_string(args.batch) + "," + std::to_string(t.latent.channels) + "," +
        std::to_string(t.latent.height) + "," + std::to_string(t.latent.width) + "]";
    for (const auto& [what, timing] :
         {std::pair{"forward+backward", t.forward_backward}, std::pair{"forward", t.forward}}) {
      std::printf("  %-16s %s (%s)  %7.2f ms  (median %7.2f, cpu %7.2f ms)\n", what,
                  latent_text.c_str(), args.resolutions[i].c_str(), timing.best_ms,
                  timing.median_ms, timing.cpu_ms);
    }
  }
}

}  // namespace

CLI::App* bench_command(CLI::App& app, Registry& registry) {
  for (CLI::App* sub : app.get_subcommands({})) {
    if (sub->get_name() == "bench") return sub;
  }
  CLI::App* bench = registry.add(app, "bench", "micro-benchmarks on this machine", nullptr);
  bench->require_subcommand(1);
  return bench;
}

void add_bench_command(CLI::App& app, Registry& registry) {
  static ModelsBenchArgs args;
  CLI::App* models =
      registry.add(*bench_command(app, registry), "models",
                   "tokenizer encode/decode frames/s and world-model forward+backward ms",
                   [] { run_bench_models(args); });
  models
      ->add_option("-c,--config", args.config_path,
                   "config whose tokenizer and world_model sections give the architectures "
                   "(default: built-in defaults)")
      ->check(CLI::ExistingFile);
  models->add_option("--set", args.overrides, "override a config key: key.path=value (repeatable)");
  models->add_option("--resolutions", args.resolutions, "frame sizes WIDTHxHEIGHT");
  models->add_option("--batch", args.batch, "frames (latents) per call")
      ->check(CLI::PositiveNumber);
  models->add_option("--repeats", args.repeats, "timed runs per measurement")
      ->check(CLI::PositiveNumber);
}

}  // namespace wmfc::cli

// `wmfc bench <what>`: micro-benchmarks on this machine, results on stdout.
//   wmfc bench models   tokenizer encode/decode frames/s and world-model forward+backward ms
// Other folders add their own child (`bench losses`, `bench train`) through bench_command().
#include <spdlog/spdlog.h>

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "cli/bench.h"
#include "cli/commands.h"
#include "cli/options.h"
#include "core/config.h"
#include "core/errors.h"
#include "core/runtime.h"
#include "models/native_tokenizer.h"
#include "models/tokenizer_factory.h"
#include "models/world_model.h"

namespace wmfc::cli {
namespace {

std::int64_t parameter_count(const torch::nn::Module& module) {
  std::int64_t n = 0;
  for (const auto& p : module.parameters())
    n += p.numel();
  return n;
}

struct ModelsBenchArgs {
  std::string config_path;
  std::vector<std::string> overrides;
  std::vector<std::string> resolutions{"256x144", "512x288"};
  int batch = 32;
  int repeats = 5;
};

void bench_models(const ModelsBenchArgs& args) {
  TokenizerOptions tokenizer_options;
  WorldModelOptions world_options =
      WorldModelOptions().latent_channels(tokenizer_options.native.latent_channels());
  if (!args.config_path.empty()) {
    read_config_sections(
        args.config_path, args.overrides, {"tokenizer", "world_model"}, [&](const Section& root) {
          tokenizer_options = tokenizer_options_from(root.child("tokenizer"));
          world_options = world_model_options_from(root.child("world_model"),
                                                   tokenizer_options.native.latent_channels());
        });
  } else if (!args.overrides.empty()) {
    throw UsageError("--set needs --config");
  }
  torch::manual_seed(0);
  // Speed does not depend on the weights: an untrained native autoencoder of the configured
  // architecture, frozen exactly as a loaded one is.
  NativeAutoencoder autoencoder(tokenizer_options.native);
  const std::int64_t tokenizer_params = parameter_count(*autoencoder);
  NativeTokenizer tokenizer(autoencoder);
  WorldModel world_model(world_options);

  std::printf(
      "wmfc bench models: %d threads, batch %d, best of %d timed runs (median; median "
      "process CPU time)\n",
      threads_in_use(), args.batch, args.repeats);
  std::printf("tokenizer native %s, %.2f M parameters\n",
              tokenizer_options.native.to_json().c_str(), tokenizer_params / 1e6);
  for (const auto& text : args.resolutions) {
    const auto [width, height] = parse_resolution(text, "--resolutions");
    const torch::Tensor images = torch::rand({args.batch, 3, height, width}) * 2 - 1;
    torch::NoGradGuard no_grad;
    const torch::Tensor latents = tokenizer.encode(images);
    const Timing enc = time_calls(args.repeats, [&] { tokenizer.encode(images); });
    const Timing dec = time_calls(args.repeats, [&] { tokenizer.decode(latents); });
    const Timing dec16 = time_calls(
        args.repeats, [&] { tokenizer.decode_values(latents, InferencePrecision::kBFloat16); });
    for (const auto& [what, t] :
         {std::pair{"encode         ", enc}, std::pair{"decode         ", dec},
          std::pair{"decode bfloat16", dec16}}) {
      std::printf("  %s %9s  %7.1f frames/s  (median %7.1f; %8.1f ms/batch, cpu %8.1f ms)\n", what,
                  text.c_str(), args.batch * 1e3 / t.best_ms, args.batch * 1e3 / t.median_ms,
                  t.best_ms, t.cpu_ms);
    }
  }

  std::printf("%s, %.2f M parameters\n", to_string(world_options).c_str(),
              parameter_count(*world_model) / 1e6);
  for (const auto& text : args.resolutions) {
    const auto [width, height] = parse_resolution(text, "--resolutions");
    const LatentShape shape = tokenizer.latent_shape(height, width);
    std::vector<std::int64_t> sizes{args.batch, shape.channels, shape.height, shape.width};
    if (world_options.history() > 1) sizes.insert(sizes.begin() + 1, world_options.history());
    const torch::Tensor history = torch::randn(sizes);
    const torch::Tensor target =
        torch::randn({args.batch, shape.channels, shape.height, shape.width});
    world_model->train();
    const Timing fwd_bwd = time_calls(args.repeats, [&] {
      world_model->zero_grad();
      torch::mse_loss(world_model(history).next_latent, target).backward();
    });
    const Timing fwd = time_calls(args.repeats, [&] {
      torch::NoGradGuard no_grad;
      world_model(history);
    });
    const std::string latent_text =
        "[" + std::to_string(args.batch) + "," + std::to_string(shape.channels) + "," +
        std::to_string(shape.height) + "," + std::to_string(shape.width) + "]";
    for (const auto& [what, t] :
         {std::pair{"forward+backward", fwd_bwd}, std::pair{"forward", fwd}}) {
      std::printf("  %-16s %s (%s)  %7.2f ms  (median %7.2f, cpu %7.2f ms)\n", what,
                  latent_text.c_str(), text.c_str(), t.best_ms, t.median_ms, t.cpu_ms);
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
                   [] { bench_models(args); });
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

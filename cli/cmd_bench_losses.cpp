// `wmfc bench losses`: forward+backward time of the composite training loss (losses/composite.h)
// on synthetic frames, per part, without the decoder (the prediction is a leaf tensor).
#include <spdlog/spdlog.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli/bench.h"
#include "cli/commands.h"
#include "cli/options.h"
#include "core/config.h"
#include "core/errors.h"
#include "core/runtime.h"
#include "losses/composite.h"
#include "models/native_tokenizer.h"
#include "models/tokenizer_factory.h"

namespace wmfc::cli {
namespace {

void print_timing(const std::string& what, const Timing& t) {
  std::printf("  %-44s %8.1f (%8.1f) ms   cpu %8.1f ms\n", what.c_str(), t.best_ms, t.median_ms,
              t.cpu_ms);
}

void bench_losses(const FrameBenchArgs& args) {
  LossOptions loss_options;
  TokenizerOptions tokenizer_options;
  if (!args.config_path.empty()) {
    read_config_sections(args.config_path, args.overrides, {"loss", "tokenizer"},
                         [&](const Section& root) {
                           loss_options = loss_options_from(root.child("loss"));
                           tokenizer_options = tokenizer_options_from(root.child("tokenizer"));
                         });
  } else if (!args.overrides.empty()) {
    throw UsageError("--set needs --config");
  }
  const auto [width, height] = parse_resolution(args.resolution, "--resolution");

  torch::manual_seed(0);
  // Speed does not depend on the weights: an untrained native tokenizer of the configured
  // architecture, frozen as a loaded one is, serves the tokenizer perceptual backend.
  auto tokenizer = std::make_shared<NativeTokenizer>(NativeAutoencoder(tokenizer_options.native));
  CompositeLoss loss(loss_options, tokenizer);
  CompositeLoss pixel_only(LossOptions(loss_options).perceptual_weight(0), tokenizer);

  const LatentShape latent = tokenizer->latent_shape(height, width);
  LossInputs in;
  in.current_frame = torch::rand({args.batch, 3, height, width}) * 2 - 1;
  in.next_frame =
      (in.current_frame.roll(2, 3) + 0.05 * torch::randn_like(in.current_frame)).clamp(-1, 1);
  const torch::Tensor pred = (in.next_frame + 0.1 * torch::randn_like(in.next_frame)).clamp(-1, 1);
  in.next_latent = torch::randn({args.batch, latent.channels, latent.height, latent.width});
  const torch::Tensor pred_latent = in.next_latent + 0.1 * torch::randn_like(in.next_latent);

  auto step = [&](CompositeLoss& l) {
    LossInputs x = in;
    x.predicted_frame = pred.clone().requires_grad_(true);
    x.predicted_latent = pred_latent.clone().requires_grad_(true);
    l(x).total.backward();
  };
  std::printf("wmfc bench losses: %d threads, batch %d at %lldx%lld, best (median) of %d runs\n",
              threads_in_use(), args.batch, static_cast<long long>(width),
              static_cast<long long>(height), args.repeats);
  std::printf("loss: %s\n", loss->description().c_str());
  print_timing("rec + cross + centre + latent, fwd+bwd",
               time_calls(args.repeats, [&] { step(pixel_only); }));
  if (loss->perceptual) {
    print_timing("perceptual " + loss->perceptual_name() + ", fwd+bwd",
                 time_calls(args.repeats, [&] {
                   torch::Tensor p = pred.clone().requires_grad_(true);
                   loss->perceptual(p, in.next_frame).mean().backward();
                 }));
  }
  print_timing("composite, every term, fwd+bwd", time_calls(args.repeats, [&] { step(loss); }));
  print_timing("composite per sample (training_loss score), fwd", time_calls(args.repeats, [&] {
                 torch::NoGradGuard no_grad;
                 LossInputs x = in;
                 x.predicted_frame = pred;
                 x.predicted_latent = pred_latent;
                 loss(x, Reduction::kNone);
               }));
}

}  // namespace

void add_bench_losses_command(CLI::App& app, Registry& registry) {
  static FrameBenchArgs args;
  CLI::App* losses =
      registry.add(*bench_command(app, registry), "losses",
                   "composite training loss forward+backward ms per part (no decoder)",
                   [] { bench_losses(args); });
  add_frame_bench_options(losses, args,
                          "config whose loss and tokenizer sections give the weights, perceptual "
                          "backend and tokenizer architecture (default: built-in defaults)",
                          "frame pairs per call", "timed runs per measurement");
}

}  // namespace wmfc::cli

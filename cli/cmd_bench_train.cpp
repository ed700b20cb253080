// `wmfc bench train`: one world-model training step (training/world_model_task.h) on synthetic
// latents and frames, split into its parts — world model forward, decode through the frozen
// tokenizer, the loss terms, backward, optimizer — with pairs/s, so the next speed-up is visible.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli/bench.h"
#include "cli/commands.h"
#include "core/errors.h"
#include "core/runtime.h"
#include "detect/experiment.h"
#include "losses/composite.h"
#include "models/native_tokenizer.h"

namespace wmfc::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

void bench_train(const FrameBenchArgs& args) {
  WorldModelOptions world_options;
  LossOptions loss_options;
  NativeAutoencoderOptions tokenizer_options;
  double lr = 1e-3;
  double weight_decay = 1e-4;
  if (!args.config_path.empty()) {
    const Experiment e = load_experiment(args.config_path, args.overrides);
    world_options = e.world_model;
    loss_options = e.loss;
    tokenizer_options = e.tokenizer.native;
    lr = e.train.trainer.lr();
    weight_decay = e.train.trainer.weight_decay();
  } else if (!args.overrides.empty()) {
    throw UsageError("--set needs --config");
  }
  const auto [width, height] = parse_resolution(args.resolution, "--resolution");

  // Speed does not depend on the weights: untrained modules of the configured architectures.
  torch::manual_seed(0);
  auto tokenizer = std::make_shared<NativeTokenizer>(NativeAutoencoder(tokenizer_options));
  WorldModel model(world_options.latent_channels(tokenizer_options.latent_channels()));
  CompositeLoss loss(loss_options, tokenizer);
  CompositeLoss pixel_only(LossOptions(loss_options).perceptual_weight(0), tokenizer);
  torch::optim::AdamW optimizer(model->parameters(),
                                torch::optim::AdamWOptions(lr).weight_decay(weight_decay));

  const LatentShape shape = tokenizer->latent_shape(height, width);
  std::vector<std::int64_t> sizes{args.batch, shape.channels, shape.height, shape.width};
  if (world_options.history() > 1) sizes.insert(sizes.begin() + 1, world_options.history());
  const torch::Tensor z_t = torch::randn(sizes);  // the history input
  const torch::Tensor z_next = newest_latent(z_t) + 0.1 * torch::randn_like(newest_latent(z_t));
  const torch::Tensor x_t = torch::rand({args.batch, 3, height, width}) * 2 - 1;
  const torch::Tensor x_next = (x_t.roll(2, 3) + 0.05 * torch::randn_like(x_t)).clamp(-1, 1);

  // Each timed step runs the parts in training order and records their wall time.
  std::map<std::string, std::vector<double>> parts;
  const std::vector<std::string> order = {"world model forward", "decode (frozen tokenizer)",
                                          "loss forward", "backward", "optimizer step"};
  auto step = [&](bool record) {
    Clock::time_point t = Clock::now();
    const WorldModelOutput out = model->forward(z_t);
    const double forward = ms_since(t);
    t = Clock::now();
    LossInputs in;
    in.predicted_frame = tokenizer->decode(out.next_latent);
    const double decode = ms_since(t);
    in.next_frame = x_next;
    in.current_frame = x_t;
    in.predicted_latent = out.next_latent;
    in.next_latent = z_next;
    t = Clock::now();
    const torch::Tensor total = loss(in).total;
    const double loss_forward = ms_since(t);
    t = Clock::now();
    optimizer.zero_grad();
    total.backward();
    const double backward = ms_since(t);
    t = Clock::now();
    optimizer.step();
    const double optimize = ms_since(t);
    if (!record) return;
    for (const auto& [name, ms] : {std::pair{order[0], forward}, std::pair{order[1], decode},
                                   std::pair{order[2], loss_forward}, std::pair{order[3], backward},
                                   std::pair{order[4], optimize}}) {
      parts[name].push_back(ms);
    }
  };
  step(false);
  for (int i = 0; i < args.repeats; ++i)
    step(true);

  // Forward time of the loss's parts on their own (no backward), to split "loss forward".
  const torch::Tensor predicted = tokenizer->decode(z_next).detach();
  auto loss_part = [&](CompositeLoss& l) {
    torch::NoGradGuard no_grad;
    l(LossInputs{predicted, x_next, x_t, z_next, z_next});
  };
  const Timing pixel = time_calls(args.repeats, [&] { loss_part(pixel_only); });
  const Timing everything = time_calls(args.repeats, [&] { loss_part(loss); });

  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  double step_ms = 0;
  for (const auto& name : order)
    step_ms += median(parts[name]);
  std::printf("wmfc bench train: %d threads, batch %d at %lldx%lld, median of %d steps\n",
              threads_in_use(), args.batch, static_cast<long long>(width),
              static_cast<long long>(height), args.repeats);
  std::printf("loss: %s\n", loss->description().c_str());
  std::printf("  %-52s %9s %7s\n", "part", "ms", "share");
  for (const auto& name : order) {
    const double ms = median(parts[name]);
    std::printf("  %-52s %9.1f %6.1f%%\n", name.c_str(), ms, 100.0 * ms / step_ms);
  }
  const double perceptual = std::max(0.0, everything.median_ms - pixel.median_ms);
  std::printf(
      "    of the loss forward, measured alone: rec + cross + centre + latent %.1f ms, "
      "perceptual (%s) %.1f ms\n",
      pixel.median_ms, loss->perceptual ? loss->perceptual_name().c_str() : "off", perceptual);
  std::printf("  %-52s %9.1f          %.1f pairs/s\n", "training step", step_ms,
              1000.0 * args.batch / step_ms);
}

}  // namespace

void add_bench_train_command(CLI::App& app, Registry& registry) {
  static FrameBenchArgs args;
  CLI::App* train = registry.add(*bench_command(app, registry), "train",
                                 "one world-model training step split into its parts, pairs/s",
                                 [] { bench_train(args); });
  add_frame_bench_options(train, args,
                          "experiment config (architectures, loss, lr; default: built-in defaults)",
                          "frame pairs per step", "timed steps");
}

}  // namespace wmfc::cli

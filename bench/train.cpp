#include "bench/train.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <utility>

#include "bench/models.h"
#include "core/runtime.h"

namespace wmfc::bench {
namespace {

using TrainClock = std::chrono::steady_clock;

double ms_since(TrainClock::time_point start) {
  return std::chrono::duration<double, std::milli>(TrainClock::now() - start).count();
}

}  // namespace

TrainBenchResult bench_train(const TrainBenchOptions& options) {
  const std::int64_t width = options.resolution.width;
  const std::int64_t height = options.resolution.height;
  const int batch = options.batch;
  // Speed does not depend on the weights: untrained modules of the configured architectures.
  torch::manual_seed(0);
  const std::shared_ptr<Tokenizer> tokenizer = untrained_tokenizer(options.tokenizer);
  WorldModel model(WorldModelOptions(options.world_model)
                       .latent_channels(tokenizer_latent_channels(options.tokenizer)));
  CompositeLoss loss(options.loss, tokenizer);
  CompositeLoss pixel_only(LossOptions(options.loss).perceptual_weight(0), tokenizer);
  torch::optim::AdamW optimizer(
      model->parameters(),
      torch::optim::AdamWOptions(options.lr).weight_decay(options.weight_decay));

  const LatentShape shape = tokenizer->latent_shape(height, width);
  std::vector<std::int64_t> sizes{batch, shape.channels, shape.height, shape.width};
  if (options.world_model.history() > 1)
    sizes.insert(sizes.begin() + 1, options.world_model.history());
  const torch::Tensor z_t = torch::randn(sizes);  // the history input
  const torch::Tensor z_next = newest_latent(z_t) + 0.1 * torch::randn_like(newest_latent(z_t));
  const torch::Tensor x_t = torch::rand({batch, 3, height, width}) * 2 - 1;
  const torch::Tensor x_next = (x_t.roll(2, 3) + 0.05 * torch::randn_like(x_t)).clamp(-1, 1);

  // Each timed step runs the parts in training order and records their wall time.
  std::map<std::string, std::vector<double>> parts;
  const std::vector<std::string> order = {"world model forward", "decode (frozen tokenizer)",
                                          "loss forward", "backward", "optimizer step"};
  auto step = [&](bool record) {
    TrainClock::time_point t = TrainClock::now();
    const WorldModelOutput out = model->forward(z_t);
    const double forward = ms_since(t);
    t = TrainClock::now();
    LossInputs in;
    in.predicted_frame = tokenizer->decode(out.next_latent);
    const double decode = ms_since(t);
    in.next_frame = x_next;
    in.current_frame = x_t;
    in.predicted_latent = out.next_latent;
    in.next_latent = z_next;
    t = TrainClock::now();
    const torch::Tensor total = loss(in).total;
    const double loss_forward = ms_since(t);
    t = TrainClock::now();
    optimizer.zero_grad();
    total.backward();
    const double backward = ms_since(t);
    t = TrainClock::now();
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
  for (int i = 0; i < options.repeats; ++i)
    step(true);

  // Forward time of the loss's parts on their own (no backward), to split "loss forward".
  const torch::Tensor predicted = tokenizer->decode(z_next).detach();
  auto loss_part = [&](CompositeLoss& l) {
    torch::NoGradGuard no_grad;
    l(LossInputs{predicted, x_next, x_t, z_next, z_next});
  };
  const Timing pixel = time_calls(options.repeats, [&] { loss_part(pixel_only); });
  const Timing everything = time_calls(options.repeats, [&] { loss_part(loss); });

  TrainBenchResult result;
  result.threads = threads_in_use();
  result.loss = loss->description();
  result.tokenizer_description = tokenizer->description();
  for (const auto& name : order) {
    result.parts.push_back({name, upper_median(parts[name])});
    result.step_ms += result.parts.back().median_ms;
  }
  result.pairs_per_second = 1000.0 * batch / result.step_ms;
  result.pixel_terms_ms = pixel.median_ms;
  result.perceptual_ms = std::max(0.0, everything.median_ms - pixel.median_ms);
  result.perceptual_name = loss->perceptual_name();
  return result;
}

}  // namespace wmfc::bench

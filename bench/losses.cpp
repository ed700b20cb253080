#include "bench/losses.h"

#include <memory>

#include "bench/models.h"
#include "core/runtime.h"

namespace wmfc::bench {

LossesBenchResult bench_losses(const LossesBenchOptions& options) {
  const std::int64_t width = options.resolution.width;
  const std::int64_t height = options.resolution.height;
  const int batch = options.batch;
  torch::manual_seed(0);
  // Speed does not depend on the weights: an untrained tokenizer of the configured backend and
  // architecture, frozen as a loaded one is, serves the tokenizer perceptual backend.
  const std::shared_ptr<Tokenizer> tokenizer = untrained_tokenizer(options.tokenizer);
  CompositeLoss loss(options.loss, tokenizer);
  CompositeLoss pixel_only(LossOptions(options.loss).perceptual_weight(0), tokenizer);

  const LatentShape latent = tokenizer->latent_shape(height, width);
  LossInputs in;
  in.current_frame = torch::rand({batch, 3, height, width}) * 2 - 1;
  in.next_frame =
      (in.current_frame.roll(2, 3) + 0.05 * torch::randn_like(in.current_frame)).clamp(-1, 1);
  const torch::Tensor pred = (in.next_frame + 0.1 * torch::randn_like(in.next_frame)).clamp(-1, 1);
  in.next_latent = torch::randn({batch, latent.channels, latent.height, latent.width});
  const torch::Tensor pred_latent = in.next_latent + 0.1 * torch::randn_like(in.next_latent);

  auto step = [&](CompositeLoss& l) {
    LossInputs x = in;
    x.predicted_frame = pred.clone().requires_grad_(true);
    x.predicted_latent = pred_latent.clone().requires_grad_(true);
    l(x).total.backward();
  };
  LossesBenchResult result;
  result.threads = threads_in_use();
  result.loss = loss->description();
  result.perceptual_name = loss->perceptual_name();
  result.pixel_terms = time_calls(options.repeats, [&] { step(pixel_only); });
  if (loss->perceptual) {
    result.perceptual = time_calls(options.repeats, [&] {
      torch::Tensor p = pred.clone().requires_grad_(true);
      loss->perceptual(p, in.next_frame).mean().backward();
    });
  }
  result.composite = time_calls(options.repeats, [&] { step(loss); });
  result.composite_per_sample = time_calls(options.repeats, [&] {
    torch::NoGradGuard no_grad;
    LossInputs x = in;
    x.predicted_frame = pred;
    x.predicted_latent = pred_latent;
    loss(x, Reduction::kNone);
  });
  return result;
}

}  // namespace wmfc::bench

#include "models/world_model.h"

#include <algorithm>
#include <sstream>
#include <vector>

#include "core/config.h"
#include "core/errors.h"
#include "models/blocks.h"

namespace wmfc {

namespace {

torch::nn::Sequential residual_blocks(std::int64_t count, std::int64_t channels) {
  torch::nn::Sequential blocks;
  for (std::int64_t i = 0; i < count; ++i)
    blocks->push_back(ResidualBlock(ResidualBlockOptions(channels)));
  return blocks;
}

torch::Tensor run(torch::nn::Sequential& blocks, torch::Tensor x) {
  return blocks->is_empty() ? x : blocks->forward(x);
}

}  // namespace

WorldModelOptions world_model_options_from(const Section& s, std::int64_t latent_channels) {
  WorldModelOptions o;
  return o.latent_channels(latent_channels)
      .width(s.int_in_range("width", o.width(), 1, 4096))
      .depth(s.int_in_range("depth", o.depth(), 0, 64))
      .bottleneck_width(s.int_in_range("bottleneck_width", o.bottleneck_width(), 0, 4096))
      .bottleneck_depth(s.int_in_range("bottleneck_depth", o.bottleneck_depth(), 0, 64))
      .history(s.int_in_range("history", o.history(), 1, 64))
      .residual(s.boolean("residual", o.residual()))
      .class_head(s.boolean("class_head", o.class_head()));
}

std::string to_string(const WorldModelOptions& o) {
  std::ostringstream s;
  s << "world_model{latent_channels=" << o.latent_channels() << ",width=" << o.width()
    << ",depth=" << o.depth() << ",history=" << o.history() << ",residual=" << o.residual();
  if (o.bottleneck_width() > 0) {
    s << ",bottleneck_width=" << o.bottleneck_width()
      << ",bottleneck_depth=" << o.bottleneck_depth();
  }
  if (o.class_head()) s << ",class_head=1";
  s << "}";
  return s.str();
}

torch::Tensor history_window(const torch::Tensor& latents, std::int64_t t, std::int64_t k) {
  if (!latents.defined() || latents.dim() != 4 || t < 0 || t >= latents.size(0) || k < 1) {
    throw DataError("history window: need latents [T,C,h,w], 0 <= t < T and k >= 1, got " +
                    (latents.defined() ? c10::str(latents.sizes()) : std::string("none")) +
                    ", t = " + std::to_string(t) + ", k = " + std::to_string(k));
  }
  if (k == 1) return latents[t];
  if (t >= k - 1) return latents.slice(0, t - k + 1, t + 1);
  std::vector<torch::Tensor> steps;
  for (std::int64_t i = t - k + 1; i <= t; ++i)
    steps.push_back(latents[std::max<std::int64_t>(0, i)]);
  return torch::stack(steps);
}

torch::Tensor newest_latent(const torch::Tensor& history) {
  return history.dim() == 5 ? history.select(1, history.size(1) - 1) : history;
}

WorldModelImpl::WorldModelImpl(const WorldModelOptions& options_) : options(options_) {
  if (options.latent_channels() < 1 || options.width() < 1 || options.depth() < 0 ||
      options.history() < 1 || options.bottleneck_width() < 0 || options.bottleneck_depth() < 0) {
    throw RuntimeError(
        "WorldModelOptions: need latent_channels, width, history >= 1 and depth, "
        "bottleneck_width, bottleneck_depth >= 0, got " +
        to_string(options));
  }
  const std::int64_t in = options.history() * options.latent_channels();
  const std::int64_t w = options.width();
  conv_in =
      register_module("conv_in", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, w, 3).padding(1)));
  blocks = register_module("blocks", residual_blocks(options.depth(), w));
  if (options.bottleneck_width() > 0) {
    const std::int64_t b = options.bottleneck_width();
    down = register_module(
        "down", torch::nn::Conv2d(torch::nn::Conv2dOptions(w, b, 3).stride(2).padding(1)));
    bottleneck = register_module("bottleneck", residual_blocks(options.bottleneck_depth(), b));
    context = register_module("context", torch::nn::Linear(b, b));
    up = register_module("up", torch::nn::Conv2d(torch::nn::Conv2dOptions(b, w, 1)));
    decoder = register_module("decoder", residual_blocks(options.depth(), w));
    // The context starts silent, so the untrained net is a plain U-net.
    torch::NoGradGuard no_grad;
    context->weight.zero_();
    context->bias.zero_();
  }
  conv_out = register_module(
      "conv_out",
      torch::nn::Conv2d(torch::nn::Conv2dOptions(w, options.latent_channels(), 3).padding(1)));
  if (options.residual()) {
    // Start from the persistence prediction ẑ_{t+1} = z_t.
    torch::NoGradGuard no_grad;
    conv_out->weight.zero_();
    conv_out->bias.zero_();
  }
  if (options.class_head()) head = register_module("head", torch::nn::Linear(w, 1));
}

WorldModelOutput WorldModelImpl::forward(const torch::Tensor& history) {
  const std::int64_t k = options.history(), c = options.latent_channels();
  const bool stacked = history.dim() == 5;
  if (!((stacked && history.size(1) == k && history.size(2) == c) ||
        (history.dim() == 4 && k == 1 && history.size(1) == c))) {
    throw DataError("world model: expected history [B," + std::to_string(k) + "," +
                    std::to_string(c) + ",h,w]" +
                    (k == 1 ? " or [B," + std::to_string(c) + ",h,w]" : "") + ", got " +
                    c10::str(history.sizes()));
  }
  const torch::Tensor current = newest_latent(history);  // z_t
  const torch::Tensor input =
      stacked ? history.reshape({history.size(0), k * c, history.size(3), history.size(4)})
              : history;
  torch::Tensor x = run(blocks, conv_in(channels_last(input)));
  if (down) {
    torch::Tensor y = run(bottleneck, down(torch::silu(x)));
    // Global context (camera pan, tilt and zoom move the whole grid): a linear map of the
    // spatial mean, added at every position.
    const torch::Tensor mean = y.mean({2, 3});
    y = y + context(mean).unsqueeze(-1).unsqueeze(-1);
    y = torch::nn::functional::interpolate(
        torch::silu(y), torch::nn::functional::InterpolateFuncOptions()
                            .size(std::vector<std::int64_t>{x.size(2), x.size(3)})
                            .mode(torch::kNearest));
    x = run(decoder, x + up(y));
  }
  WorldModelOutput out;
  const torch::Tensor features = torch::silu(x);
  const torch::Tensor f = conv_out(features).contiguous();
  if (head) out.class_logit = head(features.mean({2, 3})).squeeze(1);
  out.next_latent = options.residual() ? current + f : f;
  out.delta = options.residual() ? f : f - current;
  return out;
}

}  // namespace wmfc

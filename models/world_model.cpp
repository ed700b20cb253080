#include "models/world_model.h"

#include "core/config.h"
#include "core/errors.h"
#include "models/blocks.h"

namespace wmfc {

WorldModelOptions world_model_options_from(const Section& s, std::int64_t latent_channels) {
  WorldModelOptions o;
  return o.latent_channels(latent_channels)
      .width(s.int_in_range("width", o.width(), 1, 4096))
      .depth(s.int_in_range("depth", o.depth(), 0, 64))
      .history(s.int_in_range("history", o.history(), 1, 64))
      .residual(s.boolean("residual", o.residual()));
}

WorldModelImpl::WorldModelImpl(const WorldModelOptions& options_) : options(options_) {
  if (options.latent_channels() < 1 || options.width() < 1 || options.depth() < 0 ||
      options.history() < 1) {
    throw RuntimeError(
        "WorldModelOptions: need latent_channels, width, history >= 1 and "
        "depth >= 0, got latent_channels=" +
        std::to_string(options.latent_channels()) + " width=" + std::to_string(options.width()) +
        " depth=" + std::to_string(options.depth()) +
        " history=" + std::to_string(options.history()));
  }
  const std::int64_t in = options.history() * options.latent_channels();
  conv_in = register_module(
      "conv_in", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, options.width(), 3).padding(1)));
  blocks = register_module("blocks", torch::nn::Sequential());
  for (std::int64_t i = 0; i < options.depth(); ++i) {
    blocks->push_back(ResidualBlock(ResidualBlockOptions(options.width())));
  }
  conv_out = register_module(
      "conv_out",
      torch::nn::Conv2d(
          torch::nn::Conv2dOptions(options.width(), options.latent_channels(), 3).padding(1)));
  if (options.residual()) {
    // Start from the persistence prediction ẑ_{t+1} = z_t.
    torch::NoGradGuard no_grad;
    conv_out->weight.zero_();
    conv_out->bias.zero_();
  }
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
  const torch::Tensor current = stacked ? history.select(1, k - 1) : history;  // z_t
  const torch::Tensor input =
      stacked ? history.reshape({history.size(0), k * c, history.size(3), history.size(4)})
              : history;
  torch::Tensor x = conv_in(channels_last(input));
  if (!blocks->is_empty()) x = blocks->forward(x);
  WorldModelOutput out;
  out.delta = conv_out(torch::silu(x)).contiguous();
  out.next_latent = options.residual() ? current + out.delta : out.delta;
  return out;
}

}  // namespace wmfc

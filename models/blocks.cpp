#include "models/blocks.h"

namespace wmfc {

torch::Tensor channels_last(const torch::Tensor& x) {
  return x.dim() == 4 ? x.contiguous(at::MemoryFormat::ChannelsLast) : x;
}

torch::nn::Conv2d conv3x3(std::int64_t in, std::int64_t out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(1));
}

ResidualBlockImpl::ResidualBlockImpl(const ResidualBlockOptions& options_) : options(options_) {
  conv1 = register_module("conv1", conv3x3(options.channels(), options.channels()));
  conv2 = register_module("conv2", conv3x3(options.channels(), options.channels()));
  // A small residual branch at initialisation keeps deep stacks near the identity map, which lets
  // them train without normalisation layers.
  torch::NoGradGuard no_grad;
  conv2->weight.mul_(options.init_scale());
  conv2->bias.zero_();
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  return x + conv2(torch::silu(conv1(torch::silu(x))));
}

}  // namespace wmfc

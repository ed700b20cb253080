// Building blocks shared by the native tokenizer and the latent world model.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

namespace wmfc {

struct ResidualBlockOptions {
  explicit ResidualBlockOptions(std::int64_t channels) : channels_(channels) {}
  TORCH_ARG(std::int64_t, channels);
  // Scale of the second convolution's initial weights; 0 makes the block start as the identity.
  TORCH_ARG(double, init_scale) = 0.1;
};

// Pre-activation residual block without normalisation (cheap on CPU):
//   y = x + conv2(silu(conv1(silu(x)))),  both convolutions 3x3, same width, [B,C,H,W] → [B,C,H,W].
class ResidualBlockImpl : public torch::nn::Module {
 public:
  explicit ResidualBlockImpl(const ResidualBlockOptions& options);
  torch::Tensor forward(const torch::Tensor& x);

  ResidualBlockOptions options;
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::Conv2d conv2{nullptr};
};
TORCH_MODULE(ResidualBlock);

// `x` in channels-last (NHWC) memory order. oneDNN convolutions on the CPU run about twice as
// fast on channels-last activations at the tokenizer's sizes; the tensor's shape and values are
// unchanged (call .contiguous() before reading raw bytes).
torch::Tensor channels_last(const torch::Tensor& x);

// x·sigmoid(x). Dense bfloat16 CPU tensors that need no gradient (the scoring networks) go
// through a vectorised kernel, about three times faster than LibTorch 1.13's bfloat16 SiLU and
// within one bfloat16 ulp of the exact value; everything else goes to torch::silu.
torch::Tensor silu(const torch::Tensor& x);

// A 3x3 "same" convolution from `in` to `out` channels.
torch::nn::Conv2d conv3x3(std::int64_t in, std::int64_t out);

// A tokenizer's content hash (16 hex digits): FNV-1a of `header` (backend and architecture), then
// of every parameter and buffer of `module` (name, sizes, float32 CPU bytes).
std::string module_content_hash(const std::string& header, const torch::nn::Module& module);

// A frozen bfloat16 copy of `source` (a module holder whose Impl is built from `->options`) on
// `device`, in eval mode: the scoring networks of InferencePrecision::kBFloat16.
template <typename Holder>
Holder bfloat16_copy(const Holder& source, torch::Device device) {
  torch::NoGradGuard no_grad;
  Holder copy(source->options);
  const auto from = source->named_parameters();
  for (auto& p : copy->named_parameters())
    p.value().copy_(from[p.key()]);
  copy->to(device, torch::kBFloat16);
  copy->eval();
  for (auto& p : copy->parameters())
    p.set_requires_grad(false);
  return copy;
}

}  // namespace wmfc

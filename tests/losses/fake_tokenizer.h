// A stand-in for the frozen tokenizer in loss tests: fixed, seeded random convolutions with
// downsampling (H/2, H/4, H/8 stages, then H/16 latents), smooth activations so that finite
// differences are valid, and no trainable parameters.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "models/tokenizer.h"

namespace wmfc::testing {

class FakeTokenizer final : public Tokenizer {
 public:
  explicit FakeTokenizer(torch::Dtype dtype = torch::kFloat32, std::uint64_t seed = 7) {
    torch::manual_seed(seed);
    const std::vector<std::int64_t> widths{3, 8, 16, 16};
    for (std::size_t i = 0; i + 1 < widths.size(); ++i) {
      torch::Tensor w = torch::randn({widths[i + 1], widths[i], 3, 3}) / (3.0 * widths[i]);
      weights_.push_back(w.to(dtype));
    }
    to_latent_ = (torch::randn({4, 16, 2, 2}) / 8.0).to(dtype);
  }

  torch::Tensor encode(const torch::Tensor& images) override {
    return torch::conv2d(encoder_features(images, encoder_stages()).back(), to_latent_, {}, 2);
  }
  torch::Tensor decode(const torch::Tensor& latents) override {
    return torch::upsample_nearest2d(latents.narrow(1, 0, 3),
                                     {latents.size(2) * 16, latents.size(3) * 16});
  }
  torch::Tensor decode_values(const torch::Tensor& latents, InferencePrecision precision) override {
    torch::NoGradGuard no_grad;
    if (precision == InferencePrecision::kFloat32) return decode(latents);
    return decode(latents.to(torch::kBFloat16)).to(torch::kFloat32);
  }
  std::vector<torch::Tensor> encoder_features(const torch::Tensor& images,
                                              std::int64_t stages) override {
    std::vector<torch::Tensor> out;
    torch::Tensor h = images;
    for (std::int64_t s = 0; s < stages; ++s) {
      h = torch::tanh(torch::conv2d(h, weights_[s], {}, 2, 1));
      out.push_back(h);
    }
    return out;
  }
  std::vector<torch::Tensor> encoder_feature_values(const torch::Tensor& images,
                                                    std::int64_t stages,
                                                    InferencePrecision precision) override {
    torch::NoGradGuard no_grad;
    if (precision == InferencePrecision::kFloat32) return encoder_features(images, stages);
    std::vector<torch::Tensor> out;
    torch::Tensor h = images.to(torch::kBFloat16);
    for (std::int64_t s = 0; s < stages; ++s) {
      h = torch::tanh(torch::conv2d(h, weights_[s].to(torch::kBFloat16), {}, 2, 1));
      out.push_back(h.to(torch::kFloat32));
    }
    return out;
  }
  std::int64_t encoder_stages() const override { return 3; }
  std::int64_t feature_multiple(std::int64_t stages) const override {
    return std::int64_t{1} << stages;
  }
  LatentShape latent_shape(std::int64_t height, std::int64_t width) const override {
    return {4, height / 16, width / 16};
  }
  std::string content_hash() const override { return "0000000000000000"; }
  std::string backend() const override { return "fake"; }
  std::string description() const override { return "fake tokenizer for tests"; }
  torch::Device device() const override { return torch::kCPU; }
  void to(torch::Device) override {}

 private:
  std::vector<torch::Tensor> weights_;
  torch::Tensor to_latent_;
};

}  // namespace wmfc::testing

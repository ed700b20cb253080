// The latent world model W (DESIGN §4): predicts the next latent from the current one(s),
//   ẑ_{t+1} = z_t + f(z_{t-k+1}, …, z_t)   (residual: true, the default)
//   ẑ_{t+1} = f(z_{t-k+1}, …, z_t)         (residual: false)
// f is a residual conv net on the latent grid: conv3x3 (k·C → width) → `depth` residual blocks
// → SiLU → conv3x3 (width → C). The history of k latents is concatenated on channels; k = 1 is
// the paper. The last convolution starts at zero, so an untrained residual model predicts
// "nothing changes" (ẑ_{t+1} = z_t), the natural baseline for slowly moving inspection video.
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace wmfc {

class Section;

struct WorldModelOptions {
  TORCH_ARG(std::int64_t, latent_channels) = 16;  // C, must match the tokenizer
  TORCH_ARG(std::int64_t, width) = 48;            // channels of the hidden layers
  TORCH_ARG(std::int64_t, depth) = 2;             // residual blocks
  TORCH_ARG(std::int64_t, history) = 1;           // k latents in, oldest first
  TORCH_ARG(bool, residual) = true;               // predict z_t + f(·) instead of f(·)
};

// Reads the `world_model` section: width, depth, history, residual. latent_channels is not a
// config key: it comes from the tokenizer (pass it in).
WorldModelOptions world_model_options_from(const Section& section, std::int64_t latent_channels);

struct WorldModelOutput {
  torch::Tensor next_latent;  // ẑ_{t+1}, [B,C,h,w]
  torch::Tensor delta;        // f(·), [B,C,h,w]; equal to next_latent when residual is false
};

class WorldModelImpl : public torch::nn::Module {
 public:
  explicit WorldModelImpl(const WorldModelOptions& options = {});
  // history [B,k,C,h,w] (oldest first, z_t last), or [B,C,h,w] when k = 1.
  // Throws DataError naming the shape when it does not match the options.
  WorldModelOutput forward(const torch::Tensor& history);

  WorldModelOptions options;
  torch::nn::Conv2d conv_in{nullptr};
  torch::nn::Sequential blocks{nullptr};
  torch::nn::Conv2d conv_out{nullptr};
};
TORCH_MODULE(WorldModel);

}  // namespace wmfc

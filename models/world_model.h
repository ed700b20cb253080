// The latent world model W (DESIGN §4): predicts the next latent from the current one(s),
//   ẑ_{t+1} = W(z_{t-k+1}, …, z_t)         (residual: false, the default: the paper's direct form)
//   ẑ_{t+1} = z_t + W(z_{t-k+1}, …, z_t)   (residual: true, an option)
// The history of k latents is concatenated on channels (k = 1 is the paper). W is a conv net on
// the latent grid with a bottleneck at half resolution (bottleneck_width > 0, the default):
//
//   input [B,k·C,h,w] → conv3x3 → width, depth × ResidualBlock(width)          (kept as s)
//     → SiLU → conv3x3 stride 2 → bottleneck_width at ⌈h/2⌉×⌈w/2⌉,
//       bottleneck_depth × ResidualBlock(bottleneck_width),
//       + global context: Linear of the spatial mean, broadcast (camera motion is global)
//     → SiLU → nearest upsampling to h×w → conv1x1 → width, added to s
//   → depth × ResidualBlock(width) → SiLU → conv3x3 → C                        ẑ_{t+1} [B,C,h,w]
//
// bottleneck_width: 0 is the flat net of checkpoint format 1 (conv_in → depth blocks → conv_out,
// the same parameter names), so run folders trained before the bottleneck still load with
// `bottleneck_width: 0, residual: true, width: 48`. In the residual form the last convolution
// starts at zero: the untrained model predicts persistence, ẑ_{t+1} = z_t.
//
// class_head (beyond the paper): a linear head on the spatial mean of the last features (after
// SiLU, the input of the last convolution) gives the logit of "this pair is of the model's own
// class"; the model is trained on both classes through it (train.head_weight), and the
// `class_head` score is −log σ(logit) (calibration/scores.h).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

namespace wmfc {

class Section;

struct WorldModelOptions {
  TORCH_ARG(std::int64_t, latent_channels) = 16;  // C, must match the tokenizer
  TORCH_ARG(std::int64_t, width) = 64;            // channels at the latent grid
  TORCH_ARG(std::int64_t, depth) = 2;             // residual blocks on each side of the bottleneck
  TORCH_ARG(std::int64_t,
            bottleneck_width) = 128;              // channels at half resolution; 0 = no bottleneck
  TORCH_ARG(std::int64_t, bottleneck_depth) = 2;  // residual blocks at half resolution
  TORCH_ARG(std::int64_t, history) = 1;           // k latents in, oldest first
  TORCH_ARG(bool, residual) = false;              // predict z_t + W(·) instead of W(·)
  TORCH_ARG(bool, class_head) = false;            // the own-class logit beside ẑ_{t+1}
};

// Reads the `world_model` section: width, depth, bottleneck_width, bottleneck_depth, history,
// residual, class_head. latent_channels is not a config key: it comes from the tokenizer (pass it
// in).
WorldModelOptions world_model_options_from(const Section& section, std::int64_t latent_channels);

// The architecture in one line, e.g. "world_model{latent_channels=16,width=64,depth=2,history=1,
// residual=0,bottleneck_width=128,bottleneck_depth=2}". Without a bottleneck the line of
// checkpoint format 1 (no bottleneck keys), so older checkpoints keep their signature;
// ",class_head=1" only with the head.
std::string to_string(const WorldModelOptions& options);

// The input of pair t (z_t → z_{t+1}) from one video's latents [T,C,h,w], 0 <= t < T: z_t
// ([C,h,w]) when k = 1, else z_{t-k+1} … z_t stacked oldest first ([k,C,h,w]), with the latents
// before the first frame taken as z_0 (the camera still before the video starts). Training pairs,
// offline scoring and the live monitor all build their inputs here, so every pair t = 0 … T−2 of a
// video has one input, whatever k.
torch::Tensor history_window(const torch::Tensor& latents, std::int64_t t, std::int64_t k);

// z_t, the newest latent of a batch of inputs ([B,C,h,w] or [B,k,C,h,w]): the persistence
// prediction.
torch::Tensor newest_latent(const torch::Tensor& history);

struct WorldModelOutput {
  torch::Tensor next_latent;  // ẑ_{t+1}, [B,C,h,w]
  torch::Tensor delta;        // ẑ_{t+1} − z_t, [B,C,h,w]
  torch::Tensor class_logit;  // with class_head: logit of the model's own class, [B]
};

class WorldModelImpl : public torch::nn::Module {
 public:
  explicit WorldModelImpl(const WorldModelOptions& options = {});
  // history [B,k,C,h,w] (oldest first, z_t last), or [B,C,h,w] when k = 1.
  // Throws DataError naming the shape when it does not match the options.
  WorldModelOutput forward(const torch::Tensor& history);

  WorldModelOptions options;
  torch::nn::Conv2d conv_in{nullptr};
  torch::nn::Sequential blocks{nullptr};  // depth blocks at the latent grid (before the bottleneck)
  // Null without a bottleneck:
  torch::nn::Conv2d down{nullptr};  // width → bottleneck_width, stride 2
  torch::nn::Sequential bottleneck{nullptr};
  torch::nn::Linear context{nullptr};      // global context of the bottleneck
  torch::nn::Conv2d up{nullptr};           // bottleneck_width → width, 1x1 after upsampling
  torch::nn::Sequential decoder{nullptr};  // depth blocks at the latent grid (after the bottleneck)
  torch::nn::Conv2d conv_out{nullptr};
  torch::nn::Linear head{nullptr};  // width → 1, with class_head only
};
TORCH_MODULE(WorldModel);

}  // namespace wmfc

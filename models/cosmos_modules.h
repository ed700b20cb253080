// The network of Cosmos-0.1-Tokenizer-CI16x16 (NVIDIA/Cosmos-Tokenizer, continuous image, 16x16
// spatial compression; docs/models.md), a port whose parameter names are the reference's
// state-dict names, so NVIDIA's weights load one to one after scripts/convert_cosmos.py:
//
//   encoder: patcher (Haar, 2 levels) [B,3,H,W] → [B,48,H/4,W/4] → conv_in 3x3 → down.L (L =
//   0..n-1:
//            num_res_blocks ResnetBlocks to channels·channels_mult[L], then, for L < 2, a
//            downsample: zero pad (0,1,0,1) + 3x3 conv stride 2) → mid (block_1, attn_1, block_2)
//            → norm_out, SiLU, conv_out 3x3 → [B,z_channels,H/16,W/16];  quant_conv 1x1 → latent
//   decoder: post_quant_conv 1x1 → conv_in 3x3 → mid → up.L for L = n-1..0 (num_res_blocks + 1
//            ResnetBlocks, then, for L ≥ n-2, an upsample: nearest x2 + 3x3 conv) → norm_out, SiLU,
//            conv_out 3x3 → [B,48,H/4,W/4] → unpatcher (inverse Haar) → [B,3,H,W]
//   ResnetBlock: x' = nin_shortcut(x) + conv2(SiLU(GN(conv1(SiLU(GN(x)))))), nin_shortcut a 1x1
//                conv where the width changes; GN = GroupNorm(32 groups, eps 1e-6).
//   AttnBlock:   single-head self-attention over the H·W positions with 1x1 q, k, v, proj_out,
//                scale 1/sqrt(C), residual.
// CI16x16 reaches the configured attention resolution (32) nowhere at its training resolution
// 1024, so attention runs only in the two mid blocks; the port has no per-level attention.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

namespace wmfc {

// The architecture; the defaults are CI16x16 (the reference's `continuous_image` config).
// Fixed by the port: 3 colour channels, patch_size 4 by the Haar patcher, spatial compression 16,
// GroupNorm(32, eps 1e-6), the AE formulation (the latent is quant_conv's output).
struct CosmosOptions {
  TORCH_ARG(std::int64_t, channels) = 128;
  TORCH_ARG(std::vector<std::int64_t>, channels_mult) = std::vector<std::int64_t>{2, 4, 4};
  TORCH_ARG(std::int64_t, num_res_blocks) = 2;
  TORCH_ARG(std::int64_t, z_channels) = 16;
  TORCH_ARG(std::int64_t, latent_channels) = 16;

 public:
  bool operator==(const CosmosOptions& other) const;
  bool operator!=(const CosmosOptions& other) const { return !(*this == other); }
  // Canonical JSON: {"channels":128,"channels_mult":[2,4,4],"latent_channels":16,...}
  std::string to_json() const;
  // Inverse of to_json; DataError naming `origin` when the text is not such a description.
  static CosmosOptions from_json(const std::string& json, const std::string& origin);
};

// Downsamplings (encoder) and upsamplings (decoder) after the patcher: log2(16) − log2(4).
constexpr std::int64_t kCosmosResamplings = 2;

// The reference's patcher at patch_size 4: two levels of its Haar DWT, [B,3,H,W] → [B,48,H/4,W/4].
// Per level, channel k·C + c holds sub-band k (LL, LH, HL, HH; LH low-pass along the width) of
// input channel c: a 2x2 block's Haar sum times s²/2, s = 1/√2 rounded to float32 as the
// reference's filter taps are (so about a quarter). Its reflect padding is never read at even
// sizes. Computed by haar_forward (models/haar.h): its coefficients, reordered and scaled.
torch::Tensor cosmos_patch(const torch::Tensor& images);
// The reference's unpatcher (its inverse up to the float32 taps: a round trip scales by
// (2s²)⁴ = 1 − 1.4e-7), [B,48,h,w] in any float dtype and memory order → float32 [B,3,4h,4w]
// (float64 stays float64).
torch::Tensor cosmos_unpatch(const torch::Tensor& coefficients);

struct CosmosResnetBlockOptions {
  CosmosResnetBlockOptions(std::int64_t in_channels, std::int64_t out_channels)
      : in_channels_(in_channels), out_channels_(out_channels) {}
  TORCH_ARG(std::int64_t, in_channels);
  TORCH_ARG(std::int64_t, out_channels);
};

class CosmosResnetBlockImpl : public torch::nn::Module {
 public:
  explicit CosmosResnetBlockImpl(const CosmosResnetBlockOptions& options);
  torch::Tensor forward(const torch::Tensor& x);

  CosmosResnetBlockOptions options;
  torch::nn::GroupNorm norm1{nullptr};
  torch::nn::Conv2d conv1{nullptr};
  torch::nn::GroupNorm norm2{nullptr};
  torch::nn::Conv2d conv2{nullptr};
  torch::nn::Conv2d nin_shortcut{nullptr};  // only where in_channels != out_channels
};
TORCH_MODULE(CosmosResnetBlock);

class CosmosAttnBlockImpl : public torch::nn::Module {
 public:
  explicit CosmosAttnBlockImpl(std::int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);

  torch::nn::GroupNorm norm{nullptr};
  torch::nn::Conv2d q{nullptr}, k{nullptr}, v{nullptr}, proj_out{nullptr};
};
TORCH_MODULE(CosmosAttnBlock);

// Zero pad (0,1,0,1) + 3x3 convolution, stride 2: [B,C,H,W] → [B,C,H/2,W/2] for even H, W.
class CosmosDownsampleImpl : public torch::nn::Module {
 public:
  explicit CosmosDownsampleImpl(std::int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
};
TORCH_MODULE(CosmosDownsample);

// Nearest-neighbour x2 + 3x3 convolution: [B,C,H,W] → [B,C,2H,2W].
class CosmosUpsampleImpl : public torch::nn::Module {
 public:
  explicit CosmosUpsampleImpl(std::int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
};
TORCH_MODULE(CosmosUpsample);

// One resolution level: `block` (ResnetBlocks), then `downsample` or `upsample` where it has one.
class CosmosLevelImpl : public torch::nn::Module {
 public:
  CosmosLevelImpl(std::int64_t in_channels, std::int64_t out_channels, std::int64_t blocks,
                  bool downsample, bool upsample);
  // The blocks only (no resampling).
  torch::Tensor blocks(const torch::Tensor& x);
  torch::Tensor resample(const torch::Tensor& x);

  torch::nn::ModuleList block{nullptr};
  CosmosDownsample downsample{nullptr};
  CosmosUpsample upsample{nullptr};
};
TORCH_MODULE(CosmosLevel);

class CosmosMidImpl : public torch::nn::Module {
 public:
  explicit CosmosMidImpl(std::int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);
  CosmosResnetBlock block_1{nullptr};
  CosmosAttnBlock attn_1{nullptr};
  CosmosResnetBlock block_2{nullptr};
};
TORCH_MODULE(CosmosMid);

class CosmosEncoderImpl : public torch::nn::Module {
 public:
  explicit CosmosEncoderImpl(const CosmosOptions& options);
  // The patcher's coefficients [B,48,H/4,W/4] (H, W multiples of 16) → [B,z_channels,H/16,W/16].
  torch::Tensor forward(const torch::Tensor& coefficients);
  // Outputs of the first `count` levels' blocks (before their downsample), shallow to deep:
  // [B,channels·mult[L],H/4/2^L,W/4/2^L]; stops after the last one.
  std::vector<torch::Tensor> features(const torch::Tensor& coefficients, std::int64_t count);

  CosmosOptions options;
  torch::nn::Conv2d conv_in{nullptr};
  torch::nn::ModuleList down{nullptr};  // CosmosLevel per resolution
  CosmosMid mid{nullptr};
  torch::nn::GroupNorm norm_out{nullptr};
  torch::nn::Conv2d conv_out{nullptr};
};
TORCH_MODULE(CosmosEncoder);

class CosmosDecoderImpl : public torch::nn::Module {
 public:
  explicit CosmosDecoderImpl(const CosmosOptions& options);
  // [B,z_channels,h,w] → the patcher's coefficients [B,48,4h,4w] (in the input's memory order).
  torch::Tensor forward(const torch::Tensor& z);

  CosmosOptions options;
  torch::nn::Conv2d conv_in{nullptr};
  CosmosMid mid{nullptr};
  torch::nn::ModuleList up{
      nullptr};  // CosmosLevel per resolution, up[0] the finest; run deepest first
  torch::nn::GroupNorm norm_out{nullptr};
  torch::nn::Conv2d conv_out{nullptr};
};
TORCH_MODULE(CosmosDecoder);

struct CosmosOutput {
  torch::Tensor latent;          // [B,latent_channels,H/16,W/16]
  torch::Tensor reconstruction;  // [B,3,H,W], not clamped
};

// The whole tokenizer, named as the reference's ContinuousImageTokenizer: encoder, decoder,
// quant_conv, post_quant_conv (NVIDIA's encoder.jit holds the first two, decoder.jit the others).
class CosmosAutoencoderImpl : public torch::nn::Module {
 public:
  explicit CosmosAutoencoderImpl(const CosmosOptions& options = {});
  // images [B,3,H,W] in [-1,1], H and W multiples of 16 → latent [B,latent_channels,H/16,W/16].
  torch::Tensor encode(const torch::Tensor& images);
  // latent → the patcher's coefficients [B,48,H/4,W/4]; decode() = cosmos_unpatch of them.
  torch::Tensor decode_coefficients(const torch::Tensor& latent);
  torch::Tensor decode(const torch::Tensor& latent);
  CosmosOutput forward(const torch::Tensor& images);

  CosmosOptions options;
  CosmosEncoder encoder{nullptr};
  CosmosDecoder decoder{nullptr};
  torch::nn::Conv2d quant_conv{nullptr};
  torch::nn::Conv2d post_quant_conv{nullptr};
};
TORCH_MODULE(CosmosAutoencoder);

}  // namespace wmfc

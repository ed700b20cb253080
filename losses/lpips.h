// LPIPS (Zhang et al. 2018, "The Unreasonable Effectiveness of Deep Features as a Perceptual
// Metric", v0.1): a frozen AlexNet or VGG16 trunk (torchvision layouts), five ReLU taps,
// channel-unit-normalised features, squared difference weighted by the learned 1x1 "lin" layers,
// spatial mean, summed over taps.
//
// No ImageNet or LPIPS weights ship with wmfc: the user converts the public ones once with
// scripts/convert_lpips_weights.py into the file format below (docs/losses.md).
//
// Weight file (format version 1): a `torch.save`d dict (LibTorch: torch::pickle_save), keys
//   "kind" = "wmfc-lpips-weights", "format_version" = 1, "net" = "alex" | "vgg",
//   "features.<i>.weight", "features.<i>.bias"  torchvision's `features` indices, float32,
//   "lin.<k>.weight"                              [1, C_k, 1, 1], k = 0..4, float32.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

namespace wmfc {

constexpr int kLpipsWeightsVersion = 1;

// Features unit-normalised over channels (dim 1): x / max(‖x‖₂, 1e-10), so a zero feature
// vector stays zero and has a finite gradient.
torch::Tensor normalize_channels(const torch::Tensor& features);

// Zhang et al. 2018, eq. 1: d = Σ_l mean_hw Σ_c w_lc (x̂_lhwc − ŷ_lhwc)² over unit-normalised
// feature maps a[l], b[l] ([B,C_l,H_l,W_l]); `weights[l]` is [C_l], empty → all ones. → [B].
torch::Tensor lpips_distance(const std::vector<torch::Tensor>& a,
                             const std::vector<torch::Tensor>& b,
                             const std::vector<torch::Tensor>& weights = {});

struct LpipsOptions {
  TORCH_ARG(std::string, net) = "alex";  // "alex" | "vgg"
};

class LpipsImpl : public torch::nn::Module {
 public:
  // Randomly initialised until load_lpips_weights; RuntimeError for an unknown net.
  explicit LpipsImpl(LpipsOptions options = {});

  // a, b: [B,3,H,W] in [-1,1] (H, W ≥ 32) → [B], 0 when a == b.
  torch::Tensor forward(const torch::Tensor& a, const torch::Tensor& b);
  // The five ReLU taps of the trunk for images in [-1,1], after LPIPS's input scaling.
  std::vector<torch::Tensor> taps(const torch::Tensor& images);
  // Per-tap channel weights of the lin layers, [C_k] each.
  std::vector<torch::Tensor> channel_weights() const;
  // Channels at each tap: alex 64,192,384,256,256; vgg 64,128,256,512,512.
  const std::vector<std::int64_t>& tap_channels() const { return tap_channels_; }

  const LpipsOptions& options() const { return options_; }

  torch::nn::Sequential features{nullptr};  // torchvision's alexnet/vgg16 `features`, same indices
  torch::nn::ModuleList lin{nullptr};       // 1x1 conv, C_k → 1, no bias

 private:
  LpipsOptions options_;
  std::vector<std::int64_t> tap_after_;  // `features` index whose output is tap k
  std::vector<std::int64_t> tap_channels_;
};
TORCH_MODULE(Lpips);

// Writes `model`'s trunk and lin weights atomically in the format above.
void save_lpips_weights(const Lpips& model, const std::filesystem::path& file);
// Copies the weights of `file` into `model` and freezes it (eval, no grad). DataError naming the
// file when it is missing, not an LPIPS weight file, of a newer format version, for another net,
// or when a tensor is missing, unexpected or of the wrong shape.
void load_lpips_weights(Lpips& model, const std::filesystem::path& file);

}  // namespace wmfc

// Perceptual distance LPIPS(x̂_{t+1}, x_{t+1}) of L_hyb (DESIGN §4), two backends:
//   tokenizer (default)  LPIPS-style distance (lpips_distance, losses/lpips.h) on the frozen
//                        tokenizer's first `stages` encoder stages with uniform weights (LPIPS's
//                        `lpips=False` variant); needs no ImageNet weights.
//   lpips                AlexNet or VGG16 trunk with the LPIPS v0.1 lin layers, weights from a file
//                        the user supplies (losses/lpips.h, docs/losses.md).
// Both compare the frames after 2x2-average downscaling by `scale` (1 = model resolution).
// name() says which one is in use; every log and report shows it.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "losses/lpips.h"
#include "models/tokenizer.h"

namespace wmfc {

enum class PerceptualBackend { kTokenizer, kLpips };

struct PerceptualLossOptions {
  TORCH_ARG(PerceptualBackend, backend) = PerceptualBackend::kTokenizer;
  // Frames are average-pooled by this factor before the features (1 = model resolution).
  TORCH_ARG(std::int64_t, scale) = 2;
  // tokenizer backend: the encoder stages compared, shallow first (native: 1..3).
  TORCH_ARG(std::int64_t, stages) = 1;
  TORCH_ARG(std::string, lpips_net) = "alex";            // lpips backend: "alex" | "vgg"
  TORCH_ARG(std::filesystem::path, lpips_weights) = {};  // lpips backend: the converted weights
  // tokenizer backend: the arithmetic of features that need no gradient (scoring sets it from
  // calibration.tokenizer_precision; training keeps float32). Not a key of the `loss` section.
  TORCH_ARG(InferencePrecision, precision) = InferencePrecision::kFloat32;
};

class PerceptualLossImpl : public torch::nn::Module {
 public:
  // The tokenizer backend uses `tokenizer` (RuntimeError when null or when it has fewer than
  // `stages` encoder stages); the lpips backend loads its weights file (DataError as
  // load_lpips_weights) and ignores `tokenizer`.
  explicit PerceptualLossImpl(PerceptualLossOptions options = {},
                              std::shared_ptr<Tokenizer> tokenizer = nullptr);

  // pred, target: [B,3,H,W] in [-1,1] → [B], ≥ 0, 0 when pred == target, symmetric.
  // Differentiable w.r.t. both (a target that does not require grad builds no graph).
  // H and W multiples of `scale`; after downscaling, tokenizer backend: multiples of the
  // tokenizer's feature_multiple(stages) (native: 4, 8, 16 for 1, 2, 3 stages); lpips: ≥ 32.
  // Else DataError naming the sizes and the options.
  torch::Tensor forward(const torch::Tensor& pred, const torch::Tensor& target);

  // "tokenizer (native, 1 stage, 1/2 scale)" or "lpips (alex, 1/2 scale)".
  std::string name() const;
  const PerceptualLossOptions& options() const { return options_; }

  Lpips lpips{nullptr};  // lpips backend only

 private:
  torch::Tensor downscale(const torch::Tensor& images) const;
  std::vector<torch::Tensor> features(const torch::Tensor& images);
  PerceptualLossOptions options_;
  std::shared_ptr<Tokenizer> tokenizer_;
};
TORCH_MODULE(PerceptualLoss);

}  // namespace wmfc

// Pixel losses of DESIGN §4 on frames in [-1,1], mapped to [0,1] first:
//   L_rec   = w_mse·MSE(x̂, x) + w_ssim·(1 − SSIM(x̂, x))
//   L_cross = max(0, L_rec(x̂, x_{t+1}) − L_rec(x̂, x_t) + m)     (hinge, default)
//           =        L_rec(x̂, x_{t+1}) − L_rec(x̂, x_t)          (cross_mode: paper)
//   centre prior = L_rec on the central region (default: middle 50 % of width and height).
// All return one value per sample ([B]); all are differentiable w.r.t. both images.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "losses/ssim.h"

namespace wmfc {

// Mean squared error per sample over all but the first dimension: [B,...] → [B].
torch::Tensor mse_per_sample(const torch::Tensor& a, const torch::Tensor& b);

struct ReconstructionLossOptions {
  TORCH_ARG(double, mse_weight) = 1.0;
  TORCH_ARG(double, ssim_weight) = 1.0;
  TORCH_ARG(SsimOptions, ssim) = {};
};

// The reconstruction error split into its parts, each [B,K,R]: target k, region r.
struct ReconstructionTerms {
  torch::Tensor loss;  // w_mse·mse + w_ssim·(1 − ssim)
  torch::Tensor mse;   // on [0,1] images
  torch::Tensor ssim;
};

class ReconstructionLossImpl : public torch::nn::Module {
 public:
  explicit ReconstructionLossImpl(ReconstructionLossOptions options = {});

  // pred, target: [B,3,H,W] in [-1,1], H, W ≥ 11 → [B]. 0 when pred == target.
  torch::Tensor forward(const torch::Tensor& pred, const torch::Tensor& target);
  // The terms of pred against each target over each region of the image, in one pass
  // (losses/pixel_terms.h): the composite loss gets L_rec, the centre prior and L_cross at once.
  ReconstructionTerms terms(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                            const std::vector<ImageRegion>& regions);

  const ReconstructionLossOptions& options() const { return options_; }

 private:
  ReconstructionLossOptions options_;
};
TORCH_MODULE(ReconstructionLoss);

enum class CrossMode { kHinge, kPaper };

struct CrossTemporalLossOptions {
  TORCH_ARG(CrossMode, mode) = CrossMode::kHinge;
  TORCH_ARG(double, margin) = 0.01;  // m; hinge mode only
  TORCH_ARG(ReconstructionLossOptions, reconstruction) = {};
};

class CrossTemporalLossImpl : public torch::nn::Module {
 public:
  explicit CrossTemporalLossImpl(CrossTemporalLossOptions options = {});

  // pred x̂_{t+1}, next x_{t+1}, current x_t: [B,3,H,W] in [-1,1] → [B].
  // Hinge: ≥ 0, and 0 once the prediction is closer to x_{t+1} than to x_t by the margin.
  torch::Tensor forward(const torch::Tensor& pred, const torch::Tensor& next,
                        const torch::Tensor& current);
  // The same from the two reconstruction errors L_rec(x̂, x_{t+1}) and L_rec(x̂, x_t), [B] each.
  torch::Tensor from_errors(const torch::Tensor& rec_next, const torch::Tensor& rec_current) const;

  ReconstructionLoss reconstruction{nullptr};

 private:
  CrossTemporalLossOptions options_;
};
TORCH_MODULE(CrossTemporalLoss);

struct CentrePriorLossOptions {
  // Share of the width and of the height that the central region spans, each in (0, 1].
  TORCH_ARG(double, width_fraction) = 0.5;
  TORCH_ARG(double, height_fraction) = 0.5;
  TORCH_ARG(ReconstructionLossOptions, reconstruction) = {};
};

// The central region of an H×W frame: round(f·W) × round(f·H) pixels, centred (top/left rounded
// down). Throws DataError when it is smaller than the SSIM window.
ImageRegion centre_region(std::int64_t height, std::int64_t width, double width_fraction,
                          double height_fraction, const SsimOptions& ssim = {});

class CentrePriorLossImpl : public torch::nn::Module {
 public:
  explicit CentrePriorLossImpl(CentrePriorLossOptions options = {});

  // pred, target: [B,3,H,W] in [-1,1] → [B]: L_rec of the two images cropped to the centre.
  torch::Tensor forward(const torch::Tensor& pred, const torch::Tensor& target);
  ImageRegion region(std::int64_t height, std::int64_t width) const;

  ReconstructionLoss reconstruction{nullptr};

 private:
  CentrePriorLossOptions options_;
};
TORCH_MODULE(CentrePriorLoss);

// Mean squared latent prediction error ‖ẑ_{t+1} − z_{t+1}‖² / n per sample.
class LatentLossImpl : public torch::nn::Module {
 public:
  // predicted, target: [B,C,h,w] → [B].
  torch::Tensor forward(const torch::Tensor& predicted, const torch::Tensor& target);
};
TORCH_MODULE(LatentLoss);

}  // namespace wmfc

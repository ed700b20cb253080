// The world model's training loss (DESIGN §4, the paper's composite loss):
//   L     = L_rec + w_cross·cross + w_hyb·L_hyb
//   cross = max(0, L_rec − L_cross + m)   (cross_mode hinge)  |  L_rec − L_cross   (paper)
//   L_hyb = w_lat·‖ẑ_{t+1} − z_{t+1}‖²/n + w_perc·LPIPS(x̂_{t+1}, x_{t+1}) + w_centre·centre prior
// with L_rec = L_rec(x̂_{t+1}, x_{t+1}), L_cross = L_rec(x̂_{t+1}, x_t) (losses/reconstruction.h).
// Every weight lives in the config section `loss` (docs/losses.md). The per-sample form
// (Reduction::kNone) is the `training_loss` anomaly score; the mean is what training minimises.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "losses/perceptual.h"
#include "losses/reconstruction.h"
#include "models/tokenizer.h"

namespace wmfc {

class Section;

struct LossOptions {
  TORCH_ARG(double, mse_weight) = 1.0;   // w_mse in L_rec
  TORCH_ARG(double, ssim_weight) = 1.0;  // w_ssim in L_rec
  TORCH_ARG(CrossMode, cross_mode) = CrossMode::kHinge;
  TORCH_ARG(double, cross_margin) = 0.01;  // m
  TORCH_ARG(double, cross_weight) = 1.0;
  TORCH_ARG(double, hybrid_weight) = 0.5;
  TORCH_ARG(double, latent_weight) = 1.0;
  TORCH_ARG(double, perceptual_weight) = 1.0;
  TORCH_ARG(double, centre_weight) = 0.1;
  TORCH_ARG(double, centre_width) = 0.5;   // share of the width the centre prior covers
  TORCH_ARG(double, centre_height) = 0.5;  // share of the height
  TORCH_ARG(PerceptualLossOptions, perceptual) = {};

 public:
  ReconstructionLossOptions reconstruction() const;
};

// Reads the `loss` section (keys as in docs/losses.md); ConfigError naming the key for a value
// out of range, an unknown choice, or the lpips backend without a weights file.
LossOptions loss_options_from(const Section& section);

// One frame pair. Frames [B,3,H,W] in [-1,1]; latents [B,C,h,w]. Inputs a term does not use may
// be left undefined when its weight is 0 (current_frame: cross; latents: latent).
struct LossInputs {
  torch::Tensor predicted_frame;   // x̂_{t+1} = D(ẑ_{t+1})
  torch::Tensor next_frame;        // x_{t+1}
  torch::Tensor current_frame;     // x_t
  torch::Tensor predicted_latent;  // ẑ_{t+1}
  torch::Tensor next_latent;       // z_{t+1}
};

enum class Reduction {
  kMean,  // every term a scalar: the mean over the batch
  kNone,  // every term [B]
};

// Every term of the loss, unweighted except `rec`, `hyb` and `total` (which are the formulas
// above). Terms whose weight is 0 are not computed and read 0.
struct LossTerms {
  torch::Tensor total;
  torch::Tensor rec;         // L_rec
  torch::Tensor cross;       // hinge or paper form
  torch::Tensor hyb;         // L_hyb
  torch::Tensor latent;      // mean squared latent error
  torch::Tensor perceptual;  // LPIPS distance of the backend in use
  torch::Tensor centre;      // L_rec on the central region
  torch::Tensor mse;         // MSE(x̂_{t+1}, x_{t+1}) on [0,1] images (part of L_rec)
  torch::Tensor ssim;        // SSIM(x̂_{t+1}, x_{t+1}) (part of L_rec)

  // "total", "rec", "cross", "hyb", "latent", "perceptual", "centre", "mse", "ssim": the order of
  // values(), for log columns.
  static const std::vector<std::string>& names();
  std::vector<torch::Tensor> values() const;
  LossTerms mean() const;
};

class CompositeLossImpl : public torch::nn::Module {
 public:
  // `tokenizer`: the frozen tokenizer, needed by the default perceptual backend (when
  // perceptual_weight > 0).
  explicit CompositeLossImpl(LossOptions options = {},
                             std::shared_ptr<Tokenizer> tokenizer = nullptr);

  // Differentiable w.r.t. the predicted frame and latent. RuntimeError naming the input when one
  // a weighted term needs is missing or shapes disagree.
  LossTerms forward(const LossInputs& inputs, Reduction reduction = Reduction::kMean);

  // Perceptual backend in use ("tokenizer (native)", "lpips (alex)") or "off" (weight 0).
  std::string perceptual_name() const;
  // One line for logs: the formula's weights and the perceptual backend.
  std::string description() const;
  const LossOptions& options() const { return options_; }

  ReconstructionLoss reconstruction{nullptr};
  CrossTemporalLoss cross_temporal{nullptr};
  CentrePriorLoss centre_prior{nullptr};
  LatentLoss latent{nullptr};
  PerceptualLoss perceptual{nullptr};  // null when perceptual_weight or hybrid_weight is 0

 private:
  LossOptions options_;
};
TORCH_MODULE(CompositeLoss);

}  // namespace wmfc

// SSIM and MSE of one prediction against several targets over several regions, in one pass.
//
// The pixel losses of the composite loss compare x̂_{t+1} with x_{t+1} (whole frame and centre)
// and with x_t; computing them together shares the prediction's filtered moments and touches the
// frames once. On CPU, when only the prediction needs a gradient, a fused kernel computes the
// values and the analytic gradient (SSIM: Avanaki 2009, eqs. 7–8, restricted to the valid map);
// otherwise (targets that require grad, other devices) the same quantities come from LibTorch ops.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "losses/ssim.h"

namespace wmfc {

// Values are compared after v → scale·v + offset (0.5, 0.5 maps [-1,1] to [0,1]).
struct ValueMap {
  double scale = 1.0;
  double offset = 0.0;
};

struct PixelTerms {
  torch::Tensor ssim;  // [B,K,R]: SSIM of the images cropped to region r (ssim_regions)
  torch::Tensor mse;   // [B,K,R]: mean squared error over the pixels of region r
};

// pred and every target: [B,C,H,W], same shape, float or double; regions as for ssim_regions.
PixelTerms pixel_terms(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                       const std::vector<ImageRegion>& regions, ValueMap map = {},
                       const SsimOptions& options = {});

// The same from LibTorch ops and autograd: any device, gradients to every input.
PixelTerms pixel_terms_reference(const torch::Tensor& pred,
                                 const std::vector<torch::Tensor>& targets,
                                 const std::vector<ImageRegion>& regions, ValueMap map = {},
                                 const SsimOptions& options = {});

}  // namespace wmfc

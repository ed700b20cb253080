// The fused CPU kernel behind pixel_terms (losses/pixel_terms.h): SSIM and MSE of one prediction
// against K targets over R regions in one streaming pass per image plane, and the analytic
// gradient with respect to the prediction (SSIM: Avanaki 2009, eqs. 7–8, restricted to the valid
// map). Internal to wmfc_losses: callers have checked the inputs (pixel_terms.cpp) and pass
// contiguous CPU tensors.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "losses/pixel_terms.h"
#include "losses/ssim.h"

namespace wmfc::pixel_kernel {

// Map position (i, j) averages image rows [i, i + window) and columns [j, j + window); it
// belongs to a region when that window lies inside the region.
struct MapWindow {
  std::int64_t row0, row1, col0, col1;  // half-open, in map coordinates
  double count() const { return static_cast<double>((row1 - row0) * (col1 - col0)); }
};

// The map positions of region r for a window of `window` taps (r at least window × window).
MapWindow map_window(const ImageRegion& r, std::int64_t window);

struct FusedOutput {
  torch::Tensor ssim, mse;  // [B,K,R], pred's dtype
  torch::Tensor d_mu, d_xy, d_xx;  // [B,C,K,mh,mw] (∂S/∂μx, ∂S/∂E[xy], ∂S/∂E[x²]) or undefined
};

// pred and targets: contiguous [B,C,H,W], one float type, on CPU; taps: the 1-D window (n taps,
// map mh × mw = (H − n + 1) × (W − n + 1)); values compared after `map`; c1, c2 as in SSIM.
// with_grad: also the derivative maps that fused_backward needs.
FusedOutput fused_forward(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                          const std::vector<ImageRegion>& regions, const std::vector<double>& taps,
                          ValueMap map, double c1, double c2, bool with_grad);

// dL/dpred [B,C,H,W] from grad_ssim, grad_mse (dL/dssim, dL/dmse: contiguous [B,K,R] double) and
// the derivative maps of fused_forward for the same pred, targets, regions, taps and map.
torch::Tensor fused_backward(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                             const torch::Tensor& d_mu_maps, const torch::Tensor& d_xy_maps,
                             const torch::Tensor& d_xx_maps, const torch::Tensor& grad_ssim,
                             const torch::Tensor& grad_mse, const std::vector<ImageRegion>& regions,
                             const std::vector<double>& taps, ValueMap map);

}  // namespace wmfc::pixel_kernel

// Structural similarity (Wang et al. 2004), the convention of scikit-image's
// `structural_similarity(gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
// data_range=L, channel_axis=…)`: an 11×11 Gaussian window (σ = 1.5, truncated at 3.5σ),
// C1 = (K1·L)², C2 = (K2·L)², population (co)variances, and the SSIM map averaged over the
// positions whose whole window lies inside the image (skimage crops (win−1)/2 from each border),
// then over channels.
//
// Differentiable with respect to both images (losses/pixel_terms.h: a fused CPU kernel when only
// the first image needs a gradient, LibTorch ops otherwise).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace wmfc {

struct SsimOptions {
  TORCH_ARG(double, sigma) = 1.5;
  // Window radius = int(truncate·σ + 0.5) as in scipy.ndimage; 3.5 gives the 11-tap window.
  TORCH_ARG(double, truncate) = 3.5;
  TORCH_ARG(double, k1) = 0.01;
  TORCH_ARG(double, k2) = 0.03;
  // L: the dynamic range of the images (1 for images in [0,1]).
  TORCH_ARG(double, data_range) = 1.0;
};

// A pixel rectangle of an image: rows [top, top+height), columns [left, left+width).
struct ImageRegion {
  std::int64_t top = 0;
  std::int64_t left = 0;
  std::int64_t height = 0;
  std::int64_t width = 0;
};

// The whole of an H×W image as a region.
ImageRegion whole_image(std::int64_t height, std::int64_t width);

// Window side (2·radius + 1): 11 for the defaults.
std::int64_t ssim_window_size(const SsimOptions& options = {});
// The window's normalised 1-D Gaussian taps (the 2-D window is their outer product).
std::vector<double> ssim_window_taps(const SsimOptions& options = {});

// x, y: [B,C,H,W] float or double, same shape, values in [0, data_range]; H, W ≥ window size.
// → [B]: mean SSIM per sample (mean over channels and valid positions). 1 for x == y.
torch::Tensor ssim(const torch::Tensor& x, const torch::Tensor& y, const SsimOptions& options = {});

// → [B,R]: column r is the SSIM of the images cropped to regions[r], i.e. the mean of the SSIM
// map over the positions whose window lies inside that region (each region ≥ window size).
// Several regions share one pass over the images.
torch::Tensor ssim_regions(const torch::Tensor& x, const torch::Tensor& y,
                           const std::vector<ImageRegion>& regions,
                           const SsimOptions& options = {});

// The same quantity from LibTorch ops (conv2d + autograd): any device, slower on CPU.
torch::Tensor ssim_regions_reference(const torch::Tensor& x, const torch::Tensor& y,
                                     const std::vector<ImageRegion>& regions,
                                     const SsimOptions& options = {});

}  // namespace wmfc

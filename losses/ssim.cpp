#include "losses/ssim.h"

#include <cmath>

#include "losses/pixel_terms.h"

namespace wmfc {

namespace {

std::int64_t window_radius(const SsimOptions& options) {
  // scipy.ndimage.gaussian_filter: radius = int(truncate * sigma + 0.5).
  return static_cast<std::int64_t>(options.truncate() * options.sigma() + 0.5);
}

}  // namespace

ImageRegion whole_image(std::int64_t height, std::int64_t width) {
  return {0, 0, height, width};
}

std::int64_t ssim_window_size(const SsimOptions& options) {
  return 2 * window_radius(options) + 1;
}

std::vector<double> ssim_window_taps(const SsimOptions& options) {
  // scipy.ndimage's _gaussian_kernel1d: exp(−x²/2σ²) over [−radius, radius], normalised.
  const std::int64_t radius = window_radius(options);
  std::vector<double> taps;
  double sum = 0.0;
  for (std::int64_t k = -radius; k <= radius; ++k) {
    taps.push_back(
        std::exp(-0.5 * static_cast<double>(k * k) / (options.sigma() * options.sigma())));
    sum += taps.back();
  }
  for (double& t : taps)
    t /= sum;
  return taps;
}

torch::Tensor ssim(const torch::Tensor& x, const torch::Tensor& y, const SsimOptions& options) {
  const ImageRegion whole = x.dim() == 4 ? whole_image(x.size(2), x.size(3)) : ImageRegion{};
  return ssim_regions(x, y, {whole}, options).select(1, 0);
}

torch::Tensor ssim_regions(const torch::Tensor& x, const torch::Tensor& y,
                           const std::vector<ImageRegion>& regions, const SsimOptions& options) {
  return pixel_terms(x, {y}, regions, {}, options).ssim.select(1, 0);
}

torch::Tensor ssim_regions_reference(const torch::Tensor& x, const torch::Tensor& y,
                                     const std::vector<ImageRegion>& regions,
                                     const SsimOptions& options) {
  return pixel_terms_reference(x, {y}, regions, {}, options).ssim.select(1, 0);
}

}  // namespace wmfc

#include "losses/reconstruction.h"

#include <cmath>
#include <string>

#include "core/errors.h"
#include "losses/pixel_terms.h"
#include "losses/shape_text.h"

namespace wmfc {

namespace {

void check_same_shape(const char* what, const torch::Tensor& a, const torch::Tensor& b) {
  if (!a.defined() || !b.defined() || a.sizes() != b.sizes() || a.dim() < 1) {
    throw RuntimeError(std::string(what) + ": expected two tensors of the same shape, got " +
                       shape_text(a) + " and " + shape_text(b));
  }
}

}  // namespace

torch::Tensor mse_per_sample(const torch::Tensor& a, const torch::Tensor& b) {
  check_same_shape("mse", a, b);
  return (a - b).square().reshape({a.size(0), -1}).mean(1);
}

// ---- ReconstructionLoss ---------------------------------------------------------------------

ReconstructionLossImpl::ReconstructionLossImpl(ReconstructionLossOptions options)
    : options_(std::move(options)) {}

torch::Tensor ReconstructionLossImpl::forward(const torch::Tensor& pred,
                                              const torch::Tensor& target) {
  check_same_shape("reconstruction loss", pred, target);
  return terms(pred, {target}, {whole_image(pred.size(-2), pred.size(-1))})
      .loss.select(2, 0)
      .select(1, 0);
}

ReconstructionTerms ReconstructionLossImpl::terms(const torch::Tensor& pred,
                                                  const std::vector<torch::Tensor>& targets,
                                                  const std::vector<ImageRegion>& regions) {
  for (const torch::Tensor& target : targets)
    check_same_shape("reconstruction loss", pred, target);
  // Frames in [-1,1] are compared as [0,1] images (DESIGN §4: SSIM with L = 1).
  const PixelTerms pixel = pixel_terms(pred, targets, regions, ValueMap{0.5, 0.5}, options_.ssim());
  ReconstructionTerms out;
  out.mse = pixel.mse;
  out.ssim = pixel.ssim;
  out.loss = options_.mse_weight() * out.mse + options_.ssim_weight() * (1.0 - out.ssim);
  return out;
}

// ---- CrossTemporalLoss ----------------------------------------------------------------------

CrossTemporalLossImpl::CrossTemporalLossImpl(CrossTemporalLossOptions options)
    : options_(std::move(options)) {
  reconstruction = register_module("reconstruction", ReconstructionLoss(options_.reconstruction()));
}

torch::Tensor CrossTemporalLossImpl::forward(const torch::Tensor& pred, const torch::Tensor& next,
                                             const torch::Tensor& current) {
  return from_errors(reconstruction->forward(pred, next), reconstruction->forward(pred, current));
}

torch::Tensor CrossTemporalLossImpl::from_errors(const torch::Tensor& rec_next,
                                                 const torch::Tensor& rec_current) const {
  // The paper's L_rec − L_cross is unbounded below (a prediction can be pushed arbitrarily far
  // from x_t); the hinge stops rewarding it once the margin is met.
  const torch::Tensor gap = rec_next - rec_current;
  if (options_.mode() == CrossMode::kPaper) return gap;
  return torch::relu(gap + options_.margin());
}

// ---- CentrePriorLoss ------------------------------------------------------------------------

ImageRegion centre_region(std::int64_t height, std::int64_t width, double width_fraction,
                          double height_fraction, const SsimOptions& ssim) {
  const auto w =
      static_cast<std::int64_t>(std::llround(width_fraction * static_cast<double>(width)));
  const auto h =
      static_cast<std::int64_t>(std::llround(height_fraction * static_cast<double>(height)));
  const std::int64_t window = ssim_window_size(ssim);
  if (w < window || h < window || w > width || h > height) {
    throw DataError("centre prior: the central " + std::to_string(w) + "x" + std::to_string(h) +
                    " region of a " + std::to_string(width) + "x" + std::to_string(height) +
                    " frame is smaller than the " + std::to_string(window) + "x" +
                    std::to_string(window) + " SSIM window (raise loss.centre_fraction)");
  }
  return {(height - h) / 2, (width - w) / 2, h, w};
}

CentrePriorLossImpl::CentrePriorLossImpl(CentrePriorLossOptions options)
    : options_(std::move(options)) {
  reconstruction = register_module("reconstruction", ReconstructionLoss(options_.reconstruction()));
}

ImageRegion CentrePriorLossImpl::region(std::int64_t height, std::int64_t width) const {
  return centre_region(height, width, options_.width_fraction(), options_.height_fraction(),
                       options_.reconstruction().ssim());
}

torch::Tensor CentrePriorLossImpl::forward(const torch::Tensor& pred, const torch::Tensor& target) {
  check_same_shape("centre prior", pred, target);
  return reconstruction->terms(pred, {target}, {region(pred.size(-2), pred.size(-1))})
      .loss.select(2, 0)
      .select(1, 0);
}

// ---- LatentLoss -----------------------------------------------------------------------------

torch::Tensor LatentLossImpl::forward(const torch::Tensor& predicted, const torch::Tensor& target) {
  check_same_shape("latent loss", predicted, target);
  return mse_per_sample(predicted, target);
}

}  // namespace wmfc

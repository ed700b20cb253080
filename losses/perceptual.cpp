#include "losses/perceptual.h"

#include <string>

#include "core/errors.h"
#include "core/tensor.h"

namespace wmfc {

PerceptualLossImpl::PerceptualLossImpl(PerceptualLossOptions options,
                                       std::shared_ptr<Tokenizer> tokenizer)
    : options_(std::move(options)), tokenizer_(std::move(tokenizer)) {
  if (options_.scale() < 1) {
    throw RuntimeError("perceptual loss: scale must be >= 1, got " +
                       std::to_string(options_.scale()));
  }
  if (options_.backend() == PerceptualBackend::kTokenizer) {
    if (!tokenizer_) {
      throw RuntimeError("perceptual loss: the tokenizer backend needs the frozen tokenizer");
    }
    if (options_.stages() < 1 || options_.stages() > tokenizer_->encoder_stages()) {
      throw RuntimeError("perceptual loss: stages must be in 1.." +
                         std::to_string(tokenizer_->encoder_stages()) + " for the " +
                         tokenizer_->backend() + " tokenizer, got " +
                         std::to_string(options_.stages()));
    }
    return;
  }
  if (options_.lpips_weights().empty()) {
    throw DataError(
        "perceptual loss: the lpips backend needs a weights file "
        "(loss.perceptual.lpips_weights; convert the public LPIPS weights with "
        "scripts/convert_lpips_weights.py, see docs/losses.md)");
  }
  lpips = register_module("lpips", Lpips(LpipsOptions().net(options_.lpips_net())));
  load_lpips_weights(lpips, options_.lpips_weights());
}

std::string PerceptualLossImpl::name() const {
  const std::string scale =
      options_.scale() == 1 ? "full scale" : "1/" + std::to_string(options_.scale()) + " scale";
  if (options_.backend() == PerceptualBackend::kTokenizer) {
    const std::int64_t n = options_.stages();
    return "tokenizer (" + tokenizer_->backend() + ", " + std::to_string(n) +
           (n == 1 ? " stage, " : " stages, ") + scale + ")";
  }
  return "lpips (" + options_.lpips_net() + ", " + scale + ")";
}

torch::Tensor PerceptualLossImpl::downscale(const torch::Tensor& images) const {
  const std::int64_t k = options_.scale();
  const std::int64_t h = images.size(2), w = images.size(3);
  const auto size = [](std::int64_t width, std::int64_t height) {
    return std::to_string(width) + "x" + std::to_string(height);
  };
  const std::string what = "perceptual loss: frames of " + size(w, h);
  if (h % k != 0 || w % k != 0) {
    throw DataError(what + " are not divisible by loss.perceptual.scale " + std::to_string(k));
  }
  const std::string scaled = what + " downscaled by loss.perceptual.scale " + std::to_string(k) +
                             " are " + size(w / k, h / k);
  if (options_.backend() == PerceptualBackend::kTokenizer) {
    const std::int64_t m = tokenizer_->feature_multiple(options_.stages());
    if ((h / k) % m != 0 || (w / k) % m != 0) {
      throw DataError(scaled + ", not multiples of " + std::to_string(m) +
                      " as loss.perceptual.stages " + std::to_string(options_.stages()) + " needs");
    }
  } else if (h / k < 32 || w / k < 32) {
    throw DataError(scaled + ", smaller than the 32x32 the lpips backend needs");
  }
  return k == 1 ? images : box_downscale(images, k);
}

std::vector<torch::Tensor> PerceptualLossImpl::features(const torch::Tensor& images) {
  const torch::Tensor small = downscale(images);
  if (options_.backend() == PerceptualBackend::kTokenizer) {
    if (!(torch::GradMode::is_enabled() && small.requires_grad()))
      return tokenizer_->encoder_feature_values(small, options_.stages(), options_.precision());
    return tokenizer_->encoder_features(small, options_.stages());
  }
  return lpips->taps(small);
}

torch::Tensor PerceptualLossImpl::forward(const torch::Tensor& pred, const torch::Tensor& target) {
  if (pred.dim() != 4 || pred.sizes() != target.sizes()) {
    throw RuntimeError("perceptual loss: prediction " + c10::str(pred.sizes()) + " and target " +
                       c10::str(target.sizes()) + " must both be [B,3,H,W]");
  }
  std::vector<torch::Tensor> target_features;
  {
    // A data target needs no graph; one that requires grad (tests, other uses) keeps it.
    torch::AutoGradMode grad_mode(torch::GradMode::is_enabled() && target.requires_grad());
    target_features = features(target);
  }
  const std::vector<torch::Tensor> pred_features = features(pred);
  if (options_.backend() == PerceptualBackend::kTokenizer) {
    return lpips_distance(pred_features, target_features);
  }
  return lpips_distance(pred_features, target_features, lpips->channel_weights());
}

}  // namespace wmfc

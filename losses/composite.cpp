#include "losses/composite.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <string>

#include "core/config.h"
#include "core/errors.h"
#include "losses/shape_text.h"

namespace wmfc {

namespace {

void require(const torch::Tensor& t, const char* name, const char* why) {
  if (!t.defined()) {
    throw RuntimeError(std::string("composite loss: ") + name + " is missing but " + why);
  }
}

}  // namespace

ReconstructionLossOptions LossOptions::reconstruction() const {
  return ReconstructionLossOptions().mse_weight(mse_weight()).ssim_weight(ssim_weight());
}

LossOptions loss_options_from(const Section& s) {
  LossOptions o;
  o.mse_weight(s.non_negative("mse_weight", o.mse_weight()));
  o.ssim_weight(s.non_negative("ssim_weight", o.ssim_weight()));
  o.cross_mode(s.choice("cross_mode", "hinge", {"hinge", "paper"}) == "paper" ? CrossMode::kPaper
                                                                              : CrossMode::kHinge);
  o.cross_margin(s.non_negative("cross_margin", o.cross_margin()));
  o.cross_weight(s.non_negative("cross_weight", o.cross_weight()));
  o.hybrid_weight(s.non_negative("hybrid_weight", o.hybrid_weight()));
  o.latent_weight(s.non_negative("latent_weight", o.latent_weight()));
  o.perceptual_weight(s.non_negative("perceptual_weight", o.perceptual_weight()));
  o.centre_weight(s.non_negative("centre_weight", o.centre_weight()));
  const std::vector<double> centre =
      s.numbers("centre_fraction", {o.centre_width(), o.centre_height()});
  if (centre.size() != 2 || !(centre[0] > 0 && centre[0] <= 1) ||
      !(centre[1] > 0 && centre[1] <= 1)) {
    std::string got;
    for (double v : centre)
      got += (got.empty() ? "" : ", ") + fmt::format("{}", v);
    s.fail("centre_fraction", "must be [width, height] with each in (0, 1], got [" + got + "]");
  }
  o.centre_width(centre[0]);
  o.centre_height(centre[1]);

  const Section p = s.child("perceptual");
  PerceptualLossOptions perceptual;
  perceptual.backend(p.choice("backend", "tokenizer", {"tokenizer", "lpips"}) == "lpips"
                         ? PerceptualBackend::kLpips
                         : PerceptualBackend::kTokenizer);
  perceptual.lpips_net(p.choice("lpips_net", "alex", {"alex", "vgg"}));
  perceptual.scale(p.positive_int("scale", perceptual.scale()));
  perceptual.stages(p.positive_int("stages", perceptual.stages()));
  perceptual.lpips_weights(p.path("lpips_weights", ""));
  if (perceptual.backend() == PerceptualBackend::kLpips && perceptual.lpips_weights().empty() &&
      o.perceptual_weight() > 0 && o.hybrid_weight() > 0) {
    p.fail("lpips_weights",
           "is required when backend is lpips (convert the public LPIPS weights "
           "with scripts/convert_lpips_weights.py, see docs/losses.md)");
  }
  o.perceptual(perceptual);
  return o;
}

// ---- LossTerms ------------------------------------------------------------------------------

const std::vector<std::string>& LossTerms::names() {
  static const std::vector<std::string> kNames{"total",      "rec",    "cross", "hyb", "latent",
                                               "perceptual", "centre", "mse",   "ssim"};
  return kNames;
}

std::vector<torch::Tensor> LossTerms::values() const {
  return {total, rec, cross, hyb, latent, perceptual, centre, mse, ssim};
}

LossTerms LossTerms::mean() const {
  return {total.mean(),      rec.mean(),    cross.mean(), hyb.mean(), latent.mean(),
          perceptual.mean(), centre.mean(), mse.mean(),   ssim.mean()};
}

// ---- CompositeLoss --------------------------------------------------------------------------

CompositeLossImpl::CompositeLossImpl(LossOptions options, std::shared_ptr<Tokenizer> tokenizer)
    : options_(std::move(options)) {
  const ReconstructionLossOptions rec = options_.reconstruction();
  reconstruction = register_module("reconstruction", ReconstructionLoss(rec));
  cross_temporal =
      register_module("cross_temporal", CrossTemporalLoss(CrossTemporalLossOptions()
                                                              .mode(options_.cross_mode())
                                                              .margin(options_.cross_margin())
                                                              .reconstruction(rec)));
  centre_prior =
      register_module("centre_prior", CentrePriorLoss(CentrePriorLossOptions()
                                                          .width_fraction(options_.centre_width())
                                                          .height_fraction(options_.centre_height())
                                                          .reconstruction(rec)));
  latent = register_module("latent", LatentLoss());
  if (options_.perceptual_weight() > 0 && options_.hybrid_weight() > 0) {
    perceptual =
        register_module("perceptual", PerceptualLoss(options_.perceptual(), std::move(tokenizer)));
  }
  spdlog::debug("loss: {}", description());
}

std::string CompositeLossImpl::perceptual_name() const {
  return perceptual ? perceptual->name() : std::string("off");
}

std::string CompositeLossImpl::description() const {
  const LossOptions& o = options_;
  return fmt::format(
      "L = rec + {}*cross + {}*hyb; rec = {}*mse + {}*(1-ssim); cross = {}; "
      "hyb = {}*latent + {}*perceptual + {}*centre (centre {}x{} of the frame); "
      "perceptual backend: {}",
      o.cross_weight(), o.hybrid_weight(), o.mse_weight(), o.ssim_weight(),
      o.cross_mode() == CrossMode::kPaper
          ? std::string("rec - rec(x_t) (paper)")
          : fmt::format("max(0, rec - rec(x_t) + {})", o.cross_margin()),
      o.latent_weight(), o.perceptual_weight(), o.centre_weight(), o.centre_width(),
      o.centre_height(), perceptual_name());
}

LossTerms CompositeLossImpl::forward(const LossInputs& in, Reduction reduction) {
  const LossOptions& o = options_;
  require(in.predicted_frame, "the predicted frame", "every loss needs it");
  require(in.next_frame, "the next frame", "every loss needs it");
  const torch::Tensor& pred = in.predicted_frame;
  if (pred.dim() != 4 || in.next_frame.sizes() != pred.sizes()) {
    throw RuntimeError("composite loss: predicted frame " + shape_text(pred) + " and next frame " +
                       shape_text(in.next_frame) + " must both be [B,3,H,W]");
  }
  const std::int64_t batch = pred.size(0);
  const bool hybrid = o.hybrid_weight() > 0;
  const bool want_cross = o.cross_weight() > 0;
  const bool want_centre = hybrid && o.centre_weight() > 0;
  const bool want_latent = hybrid && o.latent_weight() > 0;
  const torch::Tensor zero = torch::zeros({batch}, pred.options().requires_grad(false));

  std::vector<torch::Tensor> targets{in.next_frame};
  if (want_cross) {
    require(in.current_frame, "the current frame x_t", "cross_weight > 0");
    if (in.current_frame.sizes() != pred.sizes()) {
      throw RuntimeError("composite loss: current frame " + shape_text(in.current_frame) +
                         " differs from the predicted frame " + shape_text(pred));
    }
    targets.push_back(in.current_frame);
  }
  // L_rec, the centre prior and L_cross in one pass: the centre is a region of the same SSIM
  // map, x_t a second target of the same prediction.
  std::vector<ImageRegion> regions{whole_image(pred.size(2), pred.size(3))};
  if (want_centre) regions.push_back(centre_prior->region(pred.size(2), pred.size(3)));
  const ReconstructionTerms rec = reconstruction->terms(pred, targets, regions);

  LossTerms t;
  t.rec = rec.loss.select(1, 0).select(1, 0);
  t.mse = rec.mse.select(1, 0).select(1, 0);
  t.ssim = rec.ssim.select(1, 0).select(1, 0);
  t.centre = want_centre ? rec.loss.select(1, 0).select(1, 1) : zero;
  t.cross =
      want_cross ? cross_temporal->from_errors(t.rec, rec.loss.select(1, 1).select(1, 0)) : zero;
  if (want_latent) {
    require(in.predicted_latent, "the predicted latent", "latent_weight > 0");
    require(in.next_latent, "the next latent", "latent_weight > 0");
    if (in.predicted_latent.sizes() != in.next_latent.sizes() ||
        in.predicted_latent.size(0) != batch) {
      throw RuntimeError("composite loss: predicted latent " + shape_text(in.predicted_latent) +
                         " and next latent " + shape_text(in.next_latent) +
                         " must have the same shape and batch " + std::to_string(batch));
    }
    t.latent = latent->forward(in.predicted_latent, in.next_latent);
  } else {
    t.latent = zero;
  }
  t.perceptual = perceptual ? perceptual->forward(pred, in.next_frame) : zero;
  t.hyb = o.latent_weight() * t.latent + o.perceptual_weight() * t.perceptual +
          o.centre_weight() * t.centre;
  t.total = t.rec + o.cross_weight() * t.cross + o.hybrid_weight() * t.hyb;
  return reduction == Reduction::kMean ? t.mean() : t;
}

}  // namespace wmfc

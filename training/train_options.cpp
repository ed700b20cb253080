#include "training/train_options.h"

#include "core/config.h"
#include "core/errors.h"

namespace wmfc {

TrainRunOptions train_options_from(const Section& s, std::uint64_t seed,
                                   const std::string& default_out) {
  TrainRunOptions o;
  o.video_class = s.choice<VideoClass>(
      "class", "success", {{"success", VideoClass::kSuccess}, {"failure", VideoClass::kFailure}});
  o.out = s.path("out", default_out);
  TrainerOptions& t = o.trainer;
  t.epochs(s.positive_int("epochs", 10));
  t.batch_size(s.positive_int("batch_size", 32));
  t.lr(s.positive("lr", 1e-3));
  t.weight_decay(s.non_negative("weight_decay", 1e-4));
  const Section clip = s.child("clip");
  t.clip_mode(clip.choice<ClipMode>(
      "mode", "norm",
      {{"norm", ClipMode::kNorm}, {"value", ClipMode::kValue}, {"none", ClipMode::kNone}}));
  t.clip_value(clip.positive("value", 1.0));
  const Section schedule = s.child("schedule");
  t.schedule(schedule.choice<LrSchedule>(
      "kind", "none",
      {{"none", LrSchedule::kNone}, {"cosine", LrSchedule::kCosine}, {"step", LrSchedule::kStep}}));
  t.step_size(schedule.positive_int("step_size", 10));
  t.gamma(schedule.in_range("gamma", 0.5, 1e-6, 1.0));
  t.min_lr(schedule.non_negative("min_lr", 0.0));
  const Section early = s.child("early_stopping");
  o.patience = early.positive_int("patience", 15);
  o.min_delta = early.non_negative("min_delta", 1e-5);
  o.objective = s.choice<WorldModelObjective>(
      "objective", "composite",
      {{"composite", WorldModelObjective::kComposite}, {"latent", WorldModelObjective::kLatent}});
  o.latent_warmup_epochs = s.int_in_range("latent_warmup_epochs", 0, 0, 100000);
  const Section contrast = s.child("contrast");
  o.contrast_weight = contrast.non_negative("weight", 0.0);
  o.contrast_factor = contrast.positive("factor", 2.0);
  if (o.contrast_weight > 0 && o.objective != WorldModelObjective::kLatent) {
    contrast.fail("weight",
                  "the contrast term needs train.objective: latent (it compares latent "
                  "errors), got composite");
  }
  o.head_weight = s.non_negative("head_weight", 0.0);
  o.val_split = s.in_range("val_split", 0.3, 0.01, 0.99);
  const Section workers = s.child("workers");
  t.train_workers(workers.int_in_range("train", 3, 1, 64));
  t.val_workers(workers.int_in_range("val", 1, 1, 64));
  o.device = s.choice("device", "auto", {"auto", "cpu", "cuda"});
  o.frame_stride = static_cast<int>(s.int_in_range("frame_stride", 1, 1, 1000));
  t.seed(seed);
  return o;
}

torch::Device resolve_device(const std::string& device) {
  if (device == "cpu") return torch::kCPU;
  if (device == "cuda") {
    if (!torch::cuda::is_available()) {
      throw ConfigError("train.device: cuda was asked for, but this LibTorch has no CUDA device");
    }
    return torch::kCUDA;
  }
  return torch::cuda::is_available() ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU);
}

}  // namespace wmfc

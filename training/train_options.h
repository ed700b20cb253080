// The `train` config section, shared by `wmfc train` and `wmfc tokenizer train`:
//
//   train:
//     class: success            # success | failure (world models; ignored by the tokenizer)
//     out: runs/success         # run folder (DESIGN §6)
//     epochs: 10
//     batch_size: 32
//     lr: 0.001
//     weight_decay: 0.0001      # AdamW
//     clip: {mode: norm, value: 1.0}                # norm | value | none
//     schedule: {kind: none, step_size: 10, gamma: 0.5, min_lr: 0.0}   # none | cosine | step
//     early_stopping: {patience: 15, min_delta: 0.00001}   # counted after the warm-up
//     objective: composite      # world models: composite (the paper) | latent (latent term only)
//     latent_warmup_epochs: 0   # world models, composite: first epochs on the latent term alone
//     contrast: {weight: 0.0, factor: 2.0}   # world models, latent objective: outlier exposure
//                               # on the other class's train pairs after their onset (below)
//     val_split: 0.3            # share of train videos held out when the manifest has no val split
//     workers: {train: 3, val: 1}
//     device: auto              # auto (CUDA when available, else CPU) | cpu | cuda
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>

#include "core/manifest.h"
#include "training/trainer.h"

namespace wmfc {

class Section;

// What a world model minimises (train.objective).
enum class WorldModelObjective {
  kComposite,  // the composite loss through the frozen decoder (the paper)
  kLatent,  // the latent term alone, mean((ẑ_{t+1} − z_{t+1})²), in training and validation:
            // nothing is decoded and no frames are loaded
};

struct TrainRunOptions {
  VideoClass video_class = VideoClass::kSuccess;
  std::filesystem::path out;
  TrainerOptions trainer;
  std::int64_t patience = 15;
  double min_delta = 1e-5;
  double val_split = 0.3;
  std::string device = "auto";
  // World models only (WorldModelTaskOptions): "composite" (the paper) or "latent"; with
  // composite, the first latent_warmup_epochs train on the latent term alone and early stopping
  // starts counting after them.
  WorldModelObjective objective = WorldModelObjective::kComposite;
  std::int64_t latent_warmup_epochs = 0;
  // World models, latent objective only: the other class as outliers (WorldModelTaskOptions).
  // weight 0 (the default, the paper) trains on the model's own class alone.
  double contrast_weight = 0.0;
  double contrast_factor = 2.0;
  // World models with world_model.class_head: the weight of the head's cross-entropy
  // (WorldModelTaskOptions::head_weight); 0 (the default) trains no head.
  double head_weight = 0.0;
  // The first epoch early stopping counts (after a warm-up).
  std::int64_t monitored_from() const {
    return objective == WorldModelObjective::kComposite ? latent_warmup_epochs : 0;
  }
  // Tokenizer training only: train on every frame_stride-th frame of each video (neighbouring
  // frames at 10 fps are nearly identical, so a stride of 2 halves the epoch at little cost).
  int frame_stride = 1;
};

// `default_out` names the run folder when train.out is not set.
TrainRunOptions train_options_from(const Section& section, std::uint64_t seed,
                                   const std::string& default_out);

// auto → CUDA when available, else CPU. ConfigError for cuda on a machine without it.
torch::Device resolve_device(const std::string& device);

}  // namespace wmfc

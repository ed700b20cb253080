// What the Trainer trains: a module, its samples and its loss. The world model and the native
// tokenizer are two tasks run by the same Trainer (training/world_model_task.h,
// training/tokenizer_task.h).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace wmfc {

enum class Phase { kTrain, kVal };

// One collated batch: tensors by name (e.g. "z_t", "z_next", "x_t", "x_next").
struct Batch {
  std::map<std::string, torch::Tensor> tensors;
  std::int64_t size = 0;
  const torch::Tensor& at(const std::string& name) const { return tensors.at(name); }
};

// The loss of one batch: `total` is differentiated; `terms` are logged (mean over the batch).
struct StepLoss {
  torch::Tensor total;
  std::map<std::string, torch::Tensor> terms;
};

class TrainingTask {
 public:
  virtual ~TrainingTask() = default;
  // The trainable module; its parameters and buffers are what checkpoints hold.
  virtual torch::nn::Module& module() = 0;
  virtual std::int64_t size(Phase phase) const = 0;
  // Collates samples `indices` of `phase`. Called from loader threads: must be thread-safe and
  // must not touch the module.
  virtual Batch load(Phase phase, const std::vector<std::int64_t>& indices) const = 0;
  // Forward pass and loss of a batch of `phase`. Called on the training thread, with grad mode
  // set by the Trainer. A task may train on another objective than it validates on (e.g. the
  // world model's latent-only warm-up); val_loss is always the validation phase's.
  virtual StepLoss loss(const Batch& batch, Phase phase) = 0;
  // Called before the batches of each training epoch (0-based) are loaded, also when a run
  // resumes mid-epoch; for objectives that change with the epoch.
  virtual void set_epoch(std::int64_t /*epoch*/) {}
  // One line for logs, e.g. "world model (success), 1386 train / 594 val pairs".
  virtual std::string describe() const = 0;
  // Moves the task's tensors and module to `device` before training.
  virtual void to(torch::Device device) = 0;
};

}  // namespace wmfc

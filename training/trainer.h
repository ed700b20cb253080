// The training loop and nothing else (STYLE rule 5): early stopping, checkpoints, progress and
// metric logs are callbacks (training/callbacks.h) with their own state, saved in checkpoints.
//
// Determinism: the sample order of epoch e is a permutation seeded by (seed, e), so a run resumed
// from last.pt — even one interrupted mid-epoch — ends with exactly the weights and metrics of an
// uninterrupted run.
//
// Data parallel (distribute()): each of the group's N ranks takes its part of every global batch
// of N × batch_size samples of that permutation, the gradients are summed over the ranks weighted
// by each part's size (the mean over the global batch, as one process with the N-times batch
// computes it) and every rank applies the same step. Validation pairs are split between the ranks
// and their sums reduced, so every rank sees the same metrics and early stopping stops all of
// them at the same epoch; only rank 0 writes checkpoints. A checkpoint records how many samples
// of the epoch were trained, so a run resumes at any world size.
#pragma once

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "training/task.h"

namespace wmfc {

class DistributedGroup;

// Gradient clipping: the global norm to clip_value (kNorm), every element to ±clip_value (kValue),
// or none.
enum class ClipMode { kNorm, kValue, kNone };
const char* to_string(ClipMode mode);  // "norm" | "value" | "none"

// Learning rate per epoch e of E: constant (kNone), min_lr + (lr − min_lr)(1 + cos(πe/E))/2
// (kCosine), or lr · gamma^⌊e / step_size⌋ (kStep).
enum class LrSchedule { kNone, kCosine, kStep };
const char* to_string(LrSchedule schedule);  // "none" | "cosine" | "step"

struct TrainerOptions {
  TORCH_ARG(std::int64_t, epochs) = 10;
  TORCH_ARG(std::int64_t, batch_size) = 32;
  TORCH_ARG(double, lr) = 1e-3;
  TORCH_ARG(double, weight_decay) = 1e-4;  // AdamW
  TORCH_ARG(ClipMode, clip_mode) = ClipMode::kNorm;
  TORCH_ARG(double, clip_value) = 1.0;
  TORCH_ARG(LrSchedule, schedule) = LrSchedule::kNone;
  TORCH_ARG(std::int64_t, step_size) = 10;     // step schedule: epochs between decays
  TORCH_ARG(double, gamma) = 0.5;              // step schedule: decay factor
  TORCH_ARG(double, min_lr) = 0.0;             // cosine schedule: final lr
  TORCH_ARG(std::int64_t, train_workers) = 3;  // loader threads
  TORCH_ARG(std::int64_t, val_workers) = 1;
  TORCH_ARG(std::uint64_t, seed) = 0;
  TORCH_ARG(bool, shuffle) = true;
  // Checkpoint provenance: the resolved configuration and an architecture signature that
  // a resumed or loaded checkpoint must match.
  TORCH_ARG(std::string, resolved_config) = "";
  TORCH_ARG(std::string, architecture) = "";
};

// Metrics of one finished epoch: train_loss, val_loss, train_<term>, val_<term>, lr, grad_norm,
// pairs_per_s, epoch_time_s.
struct EpochMetrics {
  std::int64_t epoch = 0;  // 1-based
  std::map<std::string, double> values;
};

class Trainer;

class Callback {
 public:
  virtual ~Callback() = default;
  // Key of this callback's state in checkpoints.
  virtual std::string name() const = 0;
  virtual void on_fit_start(Trainer& /*trainer*/) {}
  virtual void on_batch_end(Trainer& /*trainer*/, const std::map<std::string, double>& /*terms*/) {}
  virtual void on_epoch_end(Trainer& /*trainer*/, const EpochMetrics& /*metrics*/) {}
  // After every callback's on_epoch_end: the moment to write checkpoints.
  virtual void on_save_checkpoint(Trainer& /*trainer*/, const EpochMetrics& /*metrics*/) {}
  // SIGINT/SIGTERM: the current step finished; write what is needed to resume.
  virtual void on_interrupt(Trainer& /*trainer*/) {}
  virtual void on_fit_end(Trainer& /*trainer*/) {}
  virtual nlohmann::json state() const { return nlohmann::json::object(); }
  virtual void load_state(const nlohmann::json& /*state*/) {}
};

class Trainer {
 public:
  explicit Trainer(TrainerOptions options);

  void add_callback(std::shared_ptr<Callback> callback);

  // Trains data-parallel in `group` (before fit; null: a single process). Every rank of the group
  // must run the same task, options and callbacks.
  void distribute(std::shared_ptr<DistributedGroup> group);
  // True in a single process and on rank 0: the one that writes files and logs progress.
  bool is_main() const;

  // Trains `task` from scratch, or continues from the checkpoint `resume_from` when given.
  // Throws RuntimeError on a non-finite loss (naming epoch, step and term) and Interrupted when a
  // stop signal arrived (after callbacks saved their state).
  void fit(TrainingTask& task, const std::filesystem::path& resume_from = {});

  // Callbacks ask; the loop stops after the current epoch.
  void request_stop(const std::string& reason);
  bool stop_requested() const { return stop_requested_; }

  // Writes a complete checkpoint (model, optimizer, epoch/step, callback state, seed, resolved
  // config, format version) atomically; on ranks other than 0 it writes nothing.
  void save_checkpoint(const std::filesystem::path& path) const;

  const TrainerOptions& options() const { return options_; }
  std::int64_t epoch() const { return epoch_; }  // epochs completed
  std::int64_t global_step() const { return global_step_; }
  std::int64_t step_in_epoch() const { return step_in_epoch_; }
  // Steps of a whole epoch: batches of batch_size × world size samples.
  std::int64_t batches_per_epoch() const;
  double current_lr() const;
  TrainingTask& task() const { return *task_; }

 private:
  void load_checkpoint(const std::filesystem::path& path);
  void set_epoch_lr(std::int64_t epoch);
  std::vector<std::int64_t> epoch_order(std::int64_t epoch, std::int64_t size) const;
  double clip_gradients();
  // Distributed: sums the ranks' gradients, each scaled by local / global samples, and the
  // per-sample terms; returns the global batch's terms and whether any rank was asked to stop.
  std::map<std::string, double> reduce_step(const std::map<std::string, double>& terms,
                                            std::int64_t local_samples, std::int64_t global_samples,
                                            bool* stop);
  std::map<std::string, double> validate();
  // Throws RuntimeError naming the first non-finite term ("loss" is the total).
  void check_finite(const std::map<std::string, double>& terms) const;

  TrainerOptions options_;
  std::vector<std::shared_ptr<Callback>> callbacks_;
  TrainingTask* task_ = nullptr;
  std::shared_ptr<DistributedGroup> group_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
  std::int64_t epoch_ = 0;          // completed epochs
  std::int64_t step_in_epoch_ = 0;  // completed steps of the epoch in progress
  std::int64_t global_step_ = 0;
  bool stop_requested_ = false;
  std::string stop_reason_;
  // Running sums of the epoch in progress (saved on interrupt for an exact resume), over the
  // samples of every rank; samples_ is also where in the epoch's order training goes on.
  std::map<std::string, double> sums_;
  double samples_ = 0;
  double grad_norm_sum_ = 0;
  double elapsed_s_ = 0;
};

}  // namespace wmfc

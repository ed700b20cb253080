// Trainer callbacks (after Lightning's): each owns its state, which is saved in checkpoints and
// restored on --resume. They only *ask* the trainer to stop.
#pragma once

#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/progress.h"
#include "training/trainer.h"

namespace wmfc {

// Stops when `monitor` has not improved by more than `min_delta` for `patience` epochs. The
// first `start_from_epoch` epochs are not monitored (as Keras' start_from_epoch: a warm-up whose
// objective differs, training/world_model_task.h).
class EarlyStopping : public Callback {
 public:
  EarlyStopping(std::string monitor = "val_loss", std::int64_t patience = 15,
                double min_delta = 1e-5, std::string mode = "min",
                std::int64_t start_from_epoch = 0);
  std::string name() const override { return "early_stopping"; }
  void on_epoch_end(Trainer& trainer, const EpochMetrics& metrics) override;
  nlohmann::json state() const override;
  void load_state(const nlohmann::json& state) override;

  std::int64_t wait_count() const { return wait_count_; }
  std::int64_t stopped_epoch() const { return stopped_epoch_; }
  double best_score() const { return best_; }

 private:
  std::string monitor_;
  std::int64_t patience_;
  double min_delta_;
  bool minimize_;
  std::int64_t start_from_epoch_;
  double best_;
  std::int64_t wait_count_ = 0;
  std::int64_t stopped_epoch_ = 0;
};

// Writes `last.pt` every epoch (and on interrupt) and `best.pt` whenever `monitor` reaches a new
// minimum (mode min) or maximum (mode max). Both atomically.
class ModelCheckpoint : public Callback {
 public:
  explicit ModelCheckpoint(std::filesystem::path dir, std::string monitor = "val_loss",
                           std::string mode = "min");
  std::string name() const override { return "model_checkpoint"; }
  void on_save_checkpoint(Trainer& trainer, const EpochMetrics& metrics) override;
  void on_interrupt(Trainer& trainer) override;
  nlohmann::json state() const override;
  void load_state(const nlohmann::json& state) override;

  std::filesystem::path best_model_path() const { return best_path_; }
  double best_model_score() const { return best_score_; }
  std::filesystem::path last_model_path() const { return dir_ / "last.pt"; }

 private:
  std::filesystem::path dir_;
  std::string monitor_;
  bool minimize_;
  double best_score_;
  std::filesystem::path best_path_;
  std::int64_t best_epoch_ = 0;
};

// A bar over the batches of an epoch (on a terminal) and one log line per epoch, on rank 0 only.
class ProgressBar : public Callback {
 public:
  std::string name() const override { return "progress_bar"; }
  void on_batch_end(Trainer& trainer, const std::map<std::string, double>& terms) override;
  void on_epoch_end(Trainer& trainer, const EpochMetrics& metrics) override;
  void on_interrupt(Trainer& trainer) override;

 private:
  std::unique_ptr<Progress> bar_;
};

// metrics.csv and metrics.jsonl in the run folder: one row per epoch with every loss term,
// lr, grad norm, pairs/s and epoch time. Rewritten atomically each epoch, by rank 0 only.
class MetricsLogger : public Callback {
 public:
  explicit MetricsLogger(std::filesystem::path dir);
  std::string name() const override { return "metrics_logger"; }
  void on_epoch_end(Trainer& trainer, const EpochMetrics& metrics) override;
  nlohmann::json state() const override { return rows_; }
  void load_state(const nlohmann::json& state) override { rows_ = state; }
  const nlohmann::json& rows() const { return rows_; }

 private:
  std::filesystem::path dir_;
  nlohmann::json rows_ = nlohmann::json::array();
};

}  // namespace wmfc

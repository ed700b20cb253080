// The trainer tests' task: a seeded linear regression with a known optimum, and the callbacks
// and helpers the single-process and the data-parallel trainer tests share.
#pragma once

#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/interrupt.h"
#include "training/callbacks.h"
#include "training/trainer.h"

namespace wmfc::test {

// y = x·w + b + noise, learned by one Linear layer: small, seeded, with a known optimum.
class RegressionTask : public wmfc::TrainingTask {
 public:
  explicit RegressionTask(std::int64_t n_train = 96, std::int64_t n_val = 32) {
    torch::manual_seed(7);
    model_ = torch::nn::Linear(4, 1);
    const auto w = torch::tensor({{1.5}, {-2.0}, {0.5}, {3.0}});
    x_train_ = torch::randn({n_train, 4});
    y_train_ = x_train_.mm(w) + 0.7 + 0.05 * torch::randn({n_train, 1});
    x_val_ = torch::randn({n_val, 4});
    y_val_ = x_val_.mm(w) + 0.7 + 0.05 * torch::randn({n_val, 1});
  }
  torch::nn::Module& module() override { return *model_; }
  std::int64_t size(wmfc::Phase phase) const override {
    return (phase == wmfc::Phase::kTrain ? x_train_ : x_val_).size(0);
  }
  wmfc::Batch load(wmfc::Phase phase, const std::vector<std::int64_t>& indices) const override {
    const auto idx = torch::tensor(indices);
    const bool train = phase == wmfc::Phase::kTrain;
    wmfc::Batch batch;
    batch.tensors["x"] = (train ? x_train_ : x_val_).index_select(0, idx);
    batch.tensors["y"] = (train ? y_train_ : y_val_).index_select(0, idx);
    batch.size = static_cast<std::int64_t>(indices.size());
    return batch;
  }
  void set_epoch(std::int64_t epoch) override { epochs_started.push_back(epoch); }
  wmfc::StepLoss loss(const wmfc::Batch& batch, wmfc::Phase /*phase*/) override {
    auto pred = model_->forward(batch.at("x"));
    auto mse = (pred - batch.at("y")).pow(2).mean();
    auto abs = (pred - batch.at("y")).abs().mean();
    if (poison_at_step_ > 0 && ++calls_ == poison_at_step_) mse = mse * std::nan("");
    return {mse * scale_, {{"mse", mse}, {"mae", abs}}};
  }
  std::string describe() const override { return "regression"; }
  void to(torch::Device) override {}

  torch::nn::Linear model_{nullptr};
  double scale_ = 1.0;
  int poison_at_step_ = 0;
  int calls_ = 0;
  std::vector<std::int64_t> epochs_started;

 private:
  torch::Tensor x_train_, y_train_, x_val_, y_val_;
};

inline wmfc::TrainerOptions options(std::int64_t epochs) {
  return wmfc::TrainerOptions().epochs(epochs).batch_size(16).lr(0.05).seed(3).architecture(
      "linear4");
}

struct Run {
  std::shared_ptr<wmfc::EarlyStopping> early;
  std::shared_ptr<wmfc::ModelCheckpoint> checkpoint;
  std::shared_ptr<wmfc::MetricsLogger> logger;
};

inline Run add_callbacks(wmfc::Trainer& trainer, const std::filesystem::path& dir,
                         std::int64_t patience = 15) {
  Run run{std::make_shared<wmfc::EarlyStopping>("val_loss", patience, 1e-5),
          std::make_shared<wmfc::ModelCheckpoint>(dir), std::make_shared<wmfc::MetricsLogger>(dir)};
  trainer.add_callback(run.early);
  trainer.add_callback(run.logger);
  trainer.add_callback(run.checkpoint);
  return run;
}

// Raises the stop signal after `step` global steps, as SIGINT would.
class StopAfter : public wmfc::Callback {
 public:
  explicit StopAfter(std::int64_t step) : step_(step) {}
  std::string name() const override { return "stop_after"; }
  void on_batch_end(wmfc::Trainer& trainer, const std::map<std::string, double>&) override {
    if (trainer.global_step() == step_) wmfc::raise_stop_signal();
  }

 private:
  std::int64_t step_;
};

inline torch::Tensor flat_weights(torch::nn::Module& m) {
  std::vector<torch::Tensor> parts;
  for (const auto& p : m.parameters())
    parts.push_back(p.detach().flatten());
  return torch::cat(parts);
}

}  // namespace wmfc::test

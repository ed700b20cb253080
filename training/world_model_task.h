// Training the latent world model of one class (DESIGN §4): ẑ_{t+1} = W(z_t), x̂_{t+1} = D(ẑ_{t+1})
// through the frozen decoder, and the composite loss of (x̂_{t+1}, x_{t+1}, x_t, ẑ_{t+1}, z_{t+1}).
#pragma once

#include <memory>
#include <string>

#include "losses/composite.h"
#include "models/tokenizer.h"
#include "models/world_model.h"
#include "training/pair_dataset.h"
#include "training/task.h"

namespace wmfc {

// Runs the world model and the frozen decoder on a batch of pairs, returning every loss term;
// shared by training and by the `training_loss` anomaly score.
LossTerms world_model_loss(WorldModel& model, Tokenizer& tokenizer, CompositeLoss& loss,
                           const Batch& batch, Reduction reduction);

class WorldModelTask : public TrainingTask {
 public:
  WorldModelTask(WorldModel model, std::shared_ptr<Tokenizer> tokenizer, CompositeLoss loss,
                 PairDataset train, PairDataset val, std::string name);

  torch::nn::Module& module() override { return *model_; }
  std::int64_t size(Phase phase) const override;
  Batch load(Phase phase, const std::vector<std::int64_t>& indices) const override;
  StepLoss loss(const Batch& batch) override;
  std::string describe() const override;
  void to(torch::Device device) override;

  WorldModel& model() { return model_; }

 private:
  WorldModel model_;
  std::shared_ptr<Tokenizer> tokenizer_;
  CompositeLoss loss_;
  PairDataset train_;
  PairDataset val_;
  std::string name_;
  torch::Device device_ = torch::kCPU;
};

// Architecture signature stored in world-model checkpoints: a checkpoint trained with another
// width/depth/history or against another tokenizer is refused.
std::string world_model_architecture(const WorldModelOptions& options, const Tokenizer& tokenizer);

}  // namespace wmfc

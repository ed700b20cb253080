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
#include "training/train_options.h"

namespace wmfc {

// The composite loss of a predicted next latent ẑ_{t+1} [B,C,h,w] on a batch of pairs ("z_next",
// "x_t", "x_next"): x̂_{t+1} = D(ẑ_{t+1}) through the frozen decoder, then every term.
LossTerms predicted_latent_loss(const torch::Tensor& predicted, Tokenizer& tokenizer,
                                CompositeLoss& loss, const Batch& batch, Reduction reduction);

struct WorldModelTaskOptions {
  TORCH_ARG(WorldModelObjective, objective) = WorldModelObjective::kComposite;
  // With the composite objective: training epochs (the first ones) on the latent term alone. No
  // decoding, so such an epoch costs a fraction of a composite one. Validation stays the
  // composite loss, so val_loss is one quantity over the run.
  TORCH_ARG(std::int64_t, latent_warmup_epochs) = 0;
  // Outlier exposure, latent objective only: with contrast_weight > 0 each training batch of the
  // model's own pairs comes with as many pairs of the other class (set_contrast_pairs: the other
  // class's train pairs after their onset), and the loss adds
  //   contrast_weight · mean(max(0, contrast_factor · ‖z_t − z_{t+1}‖² − ‖ẑ_{t+1} − z_{t+1}‖²))
  // (per-pair means over the latent): the model is pushed to predict the other class's pairs no
  // better than contrast_factor times persistence, and predicts its own class as before.
  // Validation is the same objective on the val videos of both classes (the other class's
  // drawn alike every epoch), so early stopping keeps the epoch that does both best.
  TORCH_ARG(double, contrast_weight) = 0.0;
  TORCH_ARG(double, contrast_factor) = 2.0;
  // The class head (world_model.class_head), either objective: with head_weight > 0 each batch of
  // the model's own pairs comes with as many pairs of the other class (set_contrast_pairs, as for
  // the contrast term), and the loss adds
  //   head_weight · (BCE(logit(own pairs), 1) + BCE(logit(other pairs), 0)) / 2
  // (binary cross-entropy with logits, batch means). The prediction terms stay on the own pairs.
  // Validation adds the same term on both classes' val pairs.
  TORCH_ARG(double, head_weight) = 0.0;
};

class WorldModelTask : public TrainingTask {
 public:
  WorldModelTask(WorldModel model, std::shared_ptr<Tokenizer> tokenizer, CompositeLoss loss,
                 PairDataset train, PairDataset val, std::string name,
                 WorldModelTaskOptions options = {});

  torch::nn::Module& module() override { return *model_; }
  std::int64_t size(Phase phase) const override;
  Batch load(Phase phase, const std::vector<std::int64_t>& indices) const override;
  StepLoss loss(const Batch& batch, Phase phase) override;
  void set_epoch(std::int64_t epoch) override;
  std::string describe() const override;
  void to(torch::Device device) override;

  // The other class's train and val pairs for the contrast term and the class head; DataError
  // when either is empty while one of them is on.
  void set_contrast_pairs(PairDataset train, PairDataset val);

  WorldModel& model() { return model_; }
  const PairDataset& pairs(Phase phase) const { return phase == Phase::kTrain ? train_ : val_; }
  // Whether the training epoch in progress is a latent-only warm-up epoch.
  bool warming_up() const { return warming_up_; }
  // Whether `phase` runs on the latent term alone in the epoch in progress.
  bool latent_only(Phase phase) const;
  // Whether the loss adds the contrast term, in training and validation (contrast_weight > 0).
  bool contrast() const;
  // Whether the loss adds the class head's cross-entropy (head_weight > 0).
  bool class_head() const;
  // Whether batches carry the other class's pairs: contrast() or class_head().
  bool other_class() const;

 private:
  WorldModel model_;
  std::shared_ptr<Tokenizer> tokenizer_;
  CompositeLoss loss_;
  PairDataset train_;
  PairDataset val_;
  PairDataset contrast_train_;
  PairDataset contrast_val_;
  std::string name_;
  WorldModelTaskOptions options_;
  bool warming_up_ = false;
  std::int64_t epoch_ = 0;
  torch::Device device_ = torch::kCPU;
};

}  // namespace wmfc

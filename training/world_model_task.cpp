#include "training/world_model_task.h"

#include <sstream>

namespace wmfc {

LossTerms predicted_latent_loss(const torch::Tensor& predicted, Tokenizer& tokenizer,
                                CompositeLoss& loss, const Batch& batch, Reduction reduction) {
  LossInputs inputs;
  inputs.predicted_latent = predicted;
  inputs.next_latent = batch.at("z_next");
  inputs.predicted_frame = tokenizer.decode(predicted);
  inputs.next_frame = batch.at("x_next");
  inputs.current_frame = batch.at("x_t");
  return loss->forward(inputs, reduction);
}

LossTerms world_model_loss(WorldModel& model, Tokenizer& tokenizer, CompositeLoss& loss,
                           const Batch& batch, Reduction reduction) {
  return predicted_latent_loss(model->forward(batch.at("z_t")).next_latent, tokenizer, loss, batch,
                               reduction);
}

WorldModelTask::WorldModelTask(WorldModel model, std::shared_ptr<Tokenizer> tokenizer,
                               CompositeLoss loss, PairDataset train, PairDataset val,
                               std::string name, WorldModelTaskOptions options)
    : model_(std::move(model)),
      tokenizer_(std::move(tokenizer)),
      loss_(std::move(loss)),
      train_(std::move(train)),
      val_(std::move(val)),
      name_(std::move(name)),
      options_(options) {}

std::int64_t WorldModelTask::size(Phase phase) const {
  return pairs(phase).size();
}

void WorldModelTask::set_epoch(std::int64_t epoch) {
  warming_up_ = epoch < options_.latent_warmup_epochs();
}

bool WorldModelTask::latent_only(Phase phase) const {
  return options_.objective() == WorldModelObjective::kLatent ||
         (phase == Phase::kTrain && warming_up_);
}

Batch WorldModelTask::load(Phase phase, const std::vector<std::int64_t>& indices) const {
  // A latent-only step decodes nothing, so its batches need no frames.
  return pairs(phase).collate(indices, !latent_only(phase));
}

StepLoss WorldModelTask::loss(const Batch& batch, Phase phase) {
  Batch on_device = batch;
  if (device_ != torch::kCPU) {
    for (auto& [name, t] : on_device.tensors)
      t = t.to(device_);
  }
  StepLoss step;
  if (latent_only(phase)) {
    const torch::Tensor predicted = model_->forward(on_device.at("z_t")).next_latent;
    step.total = loss_->latent->forward(predicted, on_device.at("z_next")).mean();
    step.terms["latent"] = step.total.detach();
    return step;
  }
  const LossTerms terms = world_model_loss(model_, *tokenizer_, loss_, on_device, Reduction::kMean);
  step.total = terms.total;
  const auto& names = LossTerms::names();
  const auto values = terms.values();
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] != "total") step.terms[names[i]] = values[i].detach();
  }
  return step;
}

std::string WorldModelTask::describe() const {
  std::ostringstream s;
  s << "world model (" << name_ << ", " << to_string(model_->options) << "), " << train_.videos()
    << " train videos / " << train_.size() << " pairs, " << val_.videos() << " val videos / "
    << val_.size() << " pairs; ";
  if (options_.objective() == WorldModelObjective::kLatent) {
    s << "objective: the latent term alone, mean((z^_{t+1} - z_{t+1})^2)";
    return s.str();
  }
  if (options_.latent_warmup_epochs() > 0) {
    s << "latent-only warm-up for " << options_.latent_warmup_epochs() << " epochs, then ";
  }
  s << "loss " << loss_->description();
  return s.str();
}

void WorldModelTask::to(torch::Device device) {
  device_ = device;
  model_->to(device);
  loss_->to(device);
  tokenizer_->to(device);
}

}  // namespace wmfc

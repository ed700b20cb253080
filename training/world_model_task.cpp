#include "training/world_model_task.h"

#include <sstream>

namespace wmfc {

LossTerms world_model_loss(WorldModel& model, Tokenizer& tokenizer, CompositeLoss& loss,
                           const Batch& batch, Reduction reduction) {
  const WorldModelOutput out = model->forward(batch.at("z_t"));
  LossInputs inputs;
  inputs.predicted_latent = out.next_latent;
  inputs.next_latent = batch.at("z_next");
  inputs.predicted_frame = tokenizer.decode(out.next_latent);
  inputs.next_frame = batch.at("x_next");
  inputs.current_frame = batch.at("x_t");
  return loss->forward(inputs, reduction);
}

WorldModelTask::WorldModelTask(WorldModel model, std::shared_ptr<Tokenizer> tokenizer,
                               CompositeLoss loss, PairDataset train, PairDataset val,
                               std::string name)
    : model_(std::move(model)),
      tokenizer_(std::move(tokenizer)),
      loss_(std::move(loss)),
      train_(std::move(train)),
      val_(std::move(val)),
      name_(std::move(name)) {}

std::int64_t WorldModelTask::size(Phase phase) const {
  return phase == Phase::kTrain ? train_.size() : val_.size();
}

Batch WorldModelTask::load(Phase phase, const std::vector<std::int64_t>& indices) const {
  return (phase == Phase::kTrain ? train_ : val_).collate(indices);
}

StepLoss WorldModelTask::loss(const Batch& batch) {
  Batch on_device = batch;
  if (device_ != torch::kCPU) {
    for (auto& [name, t] : on_device.tensors)
      t = t.to(device_);
  }
  const LossTerms terms = world_model_loss(model_, *tokenizer_, loss_, on_device, Reduction::kMean);
  StepLoss step;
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
  s << "world model (" << name_ << "), " << train_.videos() << " train videos / " << train_.size()
    << " pairs, " << val_.videos() << " val videos / " << val_.size() << " pairs; loss "
    << loss_->description();
  return s.str();
}

void WorldModelTask::to(torch::Device device) {
  device_ = device;
  model_->to(device);
  loss_->to(device);
  tokenizer_->to(device);
}

std::string world_model_architecture(const WorldModelOptions& o, const Tokenizer& tokenizer) {
  std::ostringstream s;
  s << "world_model{latent_channels=" << o.latent_channels() << ",width=" << o.width()
    << ",depth=" << o.depth() << ",history=" << o.history() << ",residual=" << o.residual()
    << "}@tokenizer:" << tokenizer.content_hash();
  return s.str();
}

}  // namespace wmfc

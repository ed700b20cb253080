#include "training/world_model_task.h"

#include <random>
#include <sstream>

#include "core/errors.h"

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

WorldModelTask::WorldModelTask(WorldModel model, std::shared_ptr<Tokenizer> tokenizer,
                               CompositeLoss loss, PairDataset train, PairDataset val,
                               std::string name, WorldModelTaskOptions options)
    : model_(std::move(model)),
      tokenizer_(std::move(tokenizer)),
      loss_(std::move(loss)),
      train_(std::move(train)),
      val_(std::move(val)),
      contrast_train_(train_.history()),
      contrast_val_(train_.history()),
      name_(std::move(name)),
      options_(options) {
  if (contrast() && options_.objective() != WorldModelObjective::kLatent) {
    throw ConfigError("train.contrast: the contrast term needs train.objective: latent");
  }
  if (class_head() != model_->options.class_head()) {
    throw ConfigError(class_head()
                          ? "train.head_weight: the class head's term needs a world model with "
                            "world_model.class_head: true"
                          : "world_model.class_head: the head would stay untrained; set "
                            "train.head_weight > 0");
  }
}

std::int64_t WorldModelTask::size(Phase phase) const {
  return pairs(phase).size();
}

void WorldModelTask::set_epoch(std::int64_t epoch) {
  warming_up_ = epoch < options_.latent_warmup_epochs();
  epoch_ = epoch;
}

void WorldModelTask::set_contrast_pairs(PairDataset train, PairDataset val) {
  for (const auto& [pairs, split] :
       {std::pair<const PairDataset*, const char*>{&train, "train"}, {&val, "val"}}) {
    const std::string key = contrast() ? "train.contrast" : "train.head_weight";
    if (other_class() && pairs->size() == 0) {
      throw DataError(key + ": no " + split + " pairs of the other class to contrast " + name_ +
                      " with");
    }
    if (pairs->history() != train_.history()) {
      throw DataError(key + ": the other class's pairs have a history of " +
                      std::to_string(pairs->history()) + " latents, the model's " +
                      std::to_string(train_.history()));
    }
  }
  contrast_train_ = std::move(train);
  contrast_val_ = std::move(val);
}

bool WorldModelTask::contrast() const {
  return options_.contrast_weight() > 0;
}

bool WorldModelTask::class_head() const {
  return options_.head_weight() > 0;
}

bool WorldModelTask::other_class() const {
  return contrast() || class_head();
}

bool WorldModelTask::latent_only(Phase phase) const {
  return options_.objective() == WorldModelObjective::kLatent ||
         (phase == Phase::kTrain && warming_up_);
}

Batch WorldModelTask::load(Phase phase, const std::vector<std::int64_t>& indices) const {
  // A latent-only step decodes nothing, so its batches need no frames.
  Batch batch = pairs(phase).collate(indices, !latent_only(phase));
  if (other_class()) {
    const PairDataset& pool = phase == Phase::kTrain ? contrast_train_ : contrast_val_;
    if (pool.size() == 0) {
      throw DataError("world model task: no pairs of the other class (set_contrast_pairs)");
    }
    // The other class's pairs of a batch follow from the epoch (validation: always the same)
    // and the batch's first own pair (each starts one batch of the epoch) alone, so a resumed
    // epoch loads the same ones and loader workers share no state.
    const std::int64_t epoch = phase == Phase::kTrain ? epoch_ : 0;
    std::mt19937_64 engine(static_cast<std::uint64_t>(epoch) * 1000003ULL +
                           static_cast<std::uint64_t>(indices.empty() ? 0 : indices.front()));
    std::uniform_int_distribution<std::int64_t> pick(0, pool.size() - 1);
    std::vector<std::int64_t> others(indices.size());
    for (auto& other : others)
      other = pick(engine);
    const Batch other = pool.collate(others, false);
    batch.tensors["contrast_z_t"] = other.at("z_t");
    batch.tensors["contrast_z_next"] = other.at("z_next");
  }
  return batch;
}

StepLoss WorldModelTask::loss(const Batch& batch, Phase phase) {
  Batch on_device = batch;
  if (device_ != torch::kCPU) {
    for (auto& [name, t] : on_device.tensors)
      t = t.to(device_);
  }
  StepLoss step;
  const WorldModelOutput own = model_->forward(on_device.at("z_t"));
  WorldModelOutput other;
  if (other_class()) other = model_->forward(on_device.at("contrast_z_t"));
  if (latent_only(phase)) {
    step.total = loss_->latent->forward(own.next_latent, on_device.at("z_next")).mean();
    step.terms["latent"] = step.total.detach();
    if (contrast()) {
      const torch::Tensor& z_t = on_device.at("contrast_z_t");
      const torch::Tensor& z_next = on_device.at("contrast_z_next");
      const torch::Tensor model_error = loss_->latent->forward(other.next_latent, z_next);
      const torch::Tensor persistence_error = loss_->latent->forward(newest_latent(z_t), z_next);
      const torch::Tensor hinge =
          torch::relu(options_.contrast_factor() * persistence_error - model_error).mean();
      step.total = step.total + options_.contrast_weight() * hinge;
      step.terms["contrast"] = hinge.detach();
    }
  } else {
    const LossTerms terms =
        predicted_latent_loss(own.next_latent, *tokenizer_, loss_, on_device, Reduction::kMean);
    step.total = terms.total;
    const auto& names = LossTerms::names();
    const auto values = terms.values();
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] != "total") step.terms[names[i]] = values[i].detach();
    }
  }
  if (class_head()) {
    namespace F = torch::nn::functional;
    const torch::Tensor head = 0.5 * (F::binary_cross_entropy_with_logits(
                                          own.class_logit, torch::ones_like(own.class_logit)) +
                                      F::binary_cross_entropy_with_logits(
                                          other.class_logit, torch::zeros_like(other.class_logit)));
    step.total = step.total + options_.head_weight() * head;
    step.terms["class_head"] = head.detach();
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
    if (contrast()) {
      s << ", + " << options_.contrast_weight() << " * mean(max(0, " << options_.contrast_factor()
        << " * persistence error - error)) on " << contrast_train_.videos() << " videos / "
        << contrast_train_.size() << " pairs of the other class after their onset ("
        << contrast_val_.videos() << " / " << contrast_val_.size() << " in validation)";
    }
  } else {
    if (options_.latent_warmup_epochs() > 0) {
      s << "latent-only warm-up for " << options_.latent_warmup_epochs() << " epochs, then ";
    }
    s << "loss " << loss_->description();
  }
  if (class_head()) {
    s << ", + " << options_.head_weight()
      << " * class-head cross-entropy, own pairs against as many of the other class's "
      << contrast_train_.videos() << " videos / " << contrast_train_.size()
      << " pairs after their onset";
  }
  return s.str();
}

void WorldModelTask::to(torch::Device device) {
  device_ = device;
  model_->to(device);
  loss_->to(device);
  tokenizer_->to(device);
}

}  // namespace wmfc

#include "training/trainer.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

#include "core/artifacts.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/interrupt.h"
#include "models/checkpoint.h"
#include "training/loader.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

// One rank's part of an epoch from `position` on. The global batches are consecutive chunks of
// batch × world samples of `order`; rank r takes the r-th of `world` consecutive parts of each
// (⌈len / world⌉ samples), so a rank is without samples only in a last batch shorter than the
// world. In one process: order[position…] in chunks of `batch`.
struct EpochShard {
  std::vector<std::int64_t> order;   // this rank's samples, batch after batch
  std::vector<std::int64_t> local;   // per step: this rank's samples
  std::vector<std::int64_t> global;  // per step: every rank's samples
};

EpochShard shard_epoch(const std::vector<std::int64_t>& order, std::int64_t position,
                       std::int64_t batch, std::int64_t world, std::int64_t rank) {
  EpochShard shard;
  const auto n = static_cast<std::int64_t>(order.size());
  for (std::int64_t start = position; start < n; start += batch * world) {
    const std::int64_t length = std::min(batch * world, n - start);
    const std::int64_t part = (length + world - 1) / world;
    const std::int64_t begin = std::min(length, part * rank);
    const std::int64_t end = std::min(length, part * (rank + 1));
    for (std::int64_t i = begin; i < end; ++i)
      shard.order.push_back(order[static_cast<std::size_t>(start + i)]);
    shard.local.push_back(end - begin);
    shard.global.push_back(length);
  }
  return shard;
}

// The logged terms of a loss ("loss" is its total).
std::map<std::string, double> terms_of(const StepLoss& loss) {
  std::map<std::string, double> terms{{"loss", loss.total.item<double>()}};
  for (const auto& [name, value] : loss.terms)
    terms[name] = value.item<double>();
  return terms;
}

// `terms`' values × `scale` in key order, as float64, and `extra` zeros after them: a tensor for
// all_reduce_sum.
torch::Tensor terms_tensor(const std::map<std::string, double>& terms, double scale,
                           std::int64_t extra) {
  auto packed = torch::zeros({static_cast<std::int64_t>(terms.size()) + extra}, torch::kFloat64);
  auto values = packed.accessor<double, 1>();
  std::int64_t i = 0;
  for (const auto& [name, value] : terms)
    values[i++] = value * scale;
  return packed;
}

// The inverse of terms_tensor: each value of `terms`, in key order, becomes packed[i] / divisor.
void terms_from_tensor(const torch::Tensor& packed, double divisor,
                       std::map<std::string, double>& terms) {
  const auto values = packed.accessor<double, 1>();
  std::int64_t i = 0;
  for (auto& [name, value] : terms)
    value = values[i++] / divisor;
}

}  // namespace

const char* to_string(ClipMode mode) {
  switch (mode) {
    case ClipMode::kNorm:
      return "norm";
    case ClipMode::kValue:
      return "value";
    case ClipMode::kNone:
      break;
  }
  return "none";
}

const char* to_string(LrSchedule schedule) {
  switch (schedule) {
    case LrSchedule::kCosine:
      return "cosine";
    case LrSchedule::kStep:
      return "step";
    case LrSchedule::kNone:
      break;
  }
  return "none";
}

Trainer::Trainer(TrainerOptions options) : options_(std::move(options)) {
  if (options_.epochs() < 1) throw ConfigError("train.epochs: must be >= 1");
  if (options_.batch_size() < 1) throw ConfigError("train.batch_size: must be >= 1");
}

void Trainer::add_callback(std::shared_ptr<Callback> callback) {
  callbacks_.push_back(std::move(callback));
}

void Trainer::distribute(std::shared_ptr<DistributedGroup> group) {
  group_ = std::move(group);
}

bool Trainer::is_main() const {
  return !group_ || group_->is_main();
}

void Trainer::request_stop(const std::string& reason) {
  if (!stop_requested_) spdlog::info("stopping after this epoch: {}", reason);
  stop_requested_ = true;
  stop_reason_ = reason;
}

double Trainer::current_lr() const {
  if (!optimizer_) return options_.lr();
  return static_cast<torch::optim::AdamWOptions&>(optimizer_->param_groups().front().options())
      .lr();
}

std::int64_t Trainer::batches_per_epoch() const {
  const std::int64_t global_batch = options_.batch_size() * (group_ ? group_->size() : 1);
  return task_ ? (task_->size(Phase::kTrain) + global_batch - 1) / global_batch : 0;
}

void Trainer::set_epoch_lr(std::int64_t epoch) {
  double lr = options_.lr();
  if (options_.schedule() == LrSchedule::kCosine) {
    const double progress = static_cast<double>(epoch) / static_cast<double>(options_.epochs());
    lr = options_.min_lr() +
         0.5 * (options_.lr() - options_.min_lr()) * (1 + std::cos(kPi * progress));
  } else if (options_.schedule() == LrSchedule::kStep) {
    lr = options_.lr() *
         std::pow(options_.gamma(), static_cast<double>(epoch / options_.step_size()));
  }
  for (auto& group : optimizer_->param_groups()) {
    static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
  }
}

std::vector<std::int64_t> Trainer::epoch_order(std::int64_t epoch, std::int64_t size) const {
  std::vector<std::int64_t> order(static_cast<std::size_t>(size));
  std::iota(order.begin(), order.end(), 0);
  if (options_.shuffle()) {
    std::mt19937_64 engine(options_.seed() * 1000003ULL + static_cast<std::uint64_t>(epoch));
    std::shuffle(order.begin(), order.end(), engine);
  }
  return order;
}

double Trainer::clip_gradients() {
  auto params = task_->module().parameters();
  if (options_.clip_mode() == ClipMode::kNorm) {
    return torch::nn::utils::clip_grad_norm_(params, options_.clip_value());
  }
  double squared = 0;
  for (const auto& p : params) {
    if (p.grad().defined()) squared += p.grad().pow(2).sum().item<double>();
  }
  if (options_.clip_mode() == ClipMode::kValue)
    torch::nn::utils::clip_grad_value_(params, options_.clip_value());
  return std::sqrt(squared);
}

void Trainer::check_finite(const std::map<std::string, double>& terms) const {
  auto fail = [&](const std::string& term) {
    throw RuntimeError("non-finite loss at epoch " + std::to_string(epoch_ + 1) + " step " +
                       std::to_string(step_in_epoch_ + 1) + " (global step " +
                       std::to_string(global_step_ + 1) + "): term '" + term +
                       "' is NaN or Inf; best.pt is left as it was");
  };
  for (const auto& [name, value] : terms) {
    if (name != "loss" && !std::isfinite(value)) fail(name);
  }
  if (!std::isfinite(terms.at("loss"))) fail("total");
}

std::map<std::string, double> Trainer::reduce_step(const std::map<std::string, double>& terms,
                                                   std::int64_t local_samples,
                                                   std::int64_t global_samples, bool* stop) {
  torch::NoGradGuard no_grad;
  // Each rank's loss is the mean over its part: weighted by the part's share, the sum over the
  // ranks is the mean over the global batch.
  const double share = static_cast<double>(local_samples) / static_cast<double>(global_samples);
  std::vector<torch::Tensor> tensors;
  for (auto& p : task_->module().parameters()) {
    if (!p.requires_grad()) continue;
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    if (local_samples != global_samples) p.grad().mul_(share);
    tensors.push_back(p.grad());
  }
  // The terms weighted by this rank's samples, then the stop vote.
  torch::Tensor scalars = terms_tensor(terms, static_cast<double>(local_samples), 1);
  const auto last = static_cast<std::int64_t>(terms.size());
  scalars[last] = *stop ? 1.0 : 0.0;
  tensors.push_back(scalars);
  group_->all_reduce_sum(tensors);

  std::map<std::string, double> reduced = terms;
  terms_from_tensor(scalars, static_cast<double>(global_samples), reduced);
  *stop = scalars[last].item<double>() > 0;
  return reduced;
}

std::map<std::string, double> Trainer::validate() {
  std::map<std::string, double> sums;
  const std::int64_t n = task_->size(Phase::kVal);
  if (n == 0) return sums;
  torch::NoGradGuard no_grad;
  task_->module().eval();
  // Distributed: rank r validates the r-th of `world` consecutive blocks of the pairs.
  const std::int64_t world = group_ ? group_->size() : 1;
  const std::int64_t rank = group_ ? group_->rank() : 0;
  std::vector<std::int64_t> order;
  for (std::int64_t i = n * rank / world; i < n * (rank + 1) / world; ++i)
    order.push_back(i);
  auto add = [&](const StepLoss& loss, double weight) {
    const auto terms = terms_of(loss);
    check_finite(terms);
    for (const auto& [name, value] : terms)
      sums[name] += value * weight;
  };
  if (order.empty()) {
    // A rank without pairs still names every term (with weight 0) for the reduction.
    add(task_->loss(task_->load(Phase::kVal, {0}), Phase::kVal), 0.0);
  } else {
    BatchLoader loader(*task_, Phase::kVal, order, options_.batch_size(),
                       static_cast<int>(options_.val_workers()));
    for (std::int64_t b = 0; b < loader.batches(); ++b) {
      const Batch batch = loader.next();
      add(task_->loss(batch, Phase::kVal), static_cast<double>(batch.size));
    }
  }
  if (group_) {
    torch::Tensor reduced = terms_tensor(sums, 1.0, 0);
    group_->all_reduce_sum({reduced});
    terms_from_tensor(reduced, 1.0, sums);
  }
  for (auto& [name, value] : sums)
    value /= static_cast<double>(n);
  task_->module().train();
  return sums;
}

void Trainer::fit(TrainingTask& task, const fs::path& resume_from) {
  task_ = &task;
  const std::int64_t n_train = task.size(Phase::kTrain);
  if (n_train == 0) throw DataError("training set is empty: " + task.describe());
  optimizer_ = std::make_unique<torch::optim::AdamW>(
      task.module().parameters(),
      torch::optim::AdamWOptions(options_.lr()).weight_decay(options_.weight_decay()));
  if (!resume_from.empty()) load_checkpoint(resume_from);
  if (group_) {
    // Every rank starts from rank 0's weights (they agree already when seeded alike).
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> state;
    for (const auto& p : task.module().parameters())
      state.push_back(p.detach());
    for (const auto& b : task.module().buffers())
      state.push_back(b.detach());
    group_->broadcast(state);
  }
  spdlog::info("training {}: {} epochs, batch {}, lr {}, AdamW wd {}, clip {} {}", task.describe(),
               options_.epochs(), options_.batch_size(), options_.lr(), options_.weight_decay(),
               to_string(options_.clip_mode()), options_.clip_value());
  for (auto& c : callbacks_)
    c->on_fit_start(*this);
  task.module().train();

  const std::int64_t world = group_ ? group_->size() : 1;
  const std::int64_t rank = group_ ? group_->rank() : 0;
  while (epoch_ < options_.epochs() && !stop_requested_) {
    set_epoch_lr(epoch_);
    task.set_epoch(epoch_);
    const auto order = epoch_order(epoch_, n_train);
    // samples_: how far into this epoch's order training went (a resumed run goes on there).
    const EpochShard shard =
        shard_epoch(order, static_cast<std::int64_t>(samples_), options_.batch_size(), world, rank);
    BatchLoader loader(task, Phase::kTrain, shard.order, options_.batch_size(),
                       static_cast<int>(options_.train_workers()));
    auto started = std::chrono::steady_clock::now();
    for (std::size_t s = 0; s < shard.local.size(); ++s) {
      const std::int64_t local = shard.local[s];
      const std::int64_t global = shard.global[s];
      // A rank without samples in this step computes one with weight 0, so that it takes part
      // in the reduction with every gradient.
      const Batch batch = local > 0 ? loader.next() : task.load(Phase::kTrain, {order.front()});
      const StepLoss loss = task.loss(batch, Phase::kTrain);
      std::map<std::string, double> terms = terms_of(loss);
      // A stop signal on any rank stops every rank after the same step.
      bool stop = group_ && stop_signal_received();
      optimizer_->zero_grad();
      if (group_) {
        loss.total.backward();
        terms = reduce_step(terms, local, global, &stop);
        check_finite(terms);
      } else {
        check_finite(terms);
        loss.total.backward();
      }
      const double grad_norm = clip_gradients();
      optimizer_->step();

      for (const auto& [name, value] : terms)
        sums_[name] += value * static_cast<double>(global);
      samples_ += static_cast<double>(global);
      grad_norm_sum_ += grad_norm;
      ++step_in_epoch_;
      ++global_step_;
      for (auto& c : callbacks_)
        c->on_batch_end(*this, terms);

      if (!group_) stop = stop_signal_received();
      if (stop) {
        elapsed_s_ +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        for (auto& c : callbacks_)
          c->on_interrupt(*this);
        throw Interrupted("interrupted at epoch " + std::to_string(epoch_ + 1) + " step " +
                          std::to_string(step_in_epoch_) + "; resume with --resume");
      }
    }
    elapsed_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

    EpochMetrics metrics;
    metrics.epoch = epoch_ + 1;
    for (const auto& [name, value] : sums_)
      metrics.values["train_" + name] = value / samples_;
    for (const auto& [name, value] : validate())
      metrics.values["val_" + name] = value;
    metrics.values["lr"] = current_lr();
    metrics.values["grad_norm"] = grad_norm_sum_ / static_cast<double>(step_in_epoch_);
    metrics.values["epoch_time_s"] = elapsed_s_;
    metrics.values["pairs_per_s"] = elapsed_s_ > 0 ? samples_ / elapsed_s_ : 0.0;

    ++epoch_;
    step_in_epoch_ = 0;
    sums_.clear();
    samples_ = 0;
    grad_norm_sum_ = 0;
    elapsed_s_ = 0;
    for (auto& c : callbacks_)
      c->on_epoch_end(*this, metrics);
    for (auto& c : callbacks_)
      c->on_save_checkpoint(*this, metrics);
  }
  for (auto& c : callbacks_)
    c->on_fit_end(*this);
  // Rank 0 has written its last checkpoint when the others go on.
  if (group_) group_->barrier();
}

void Trainer::save_checkpoint(const fs::path& path) const {
  if (!is_main()) return;
  torch::serialize::OutputArchive archive;
  archive.write("format_version",
                torch::tensor(static_cast<std::int64_t>(kCheckpointFormatVersion)));
  write_checkpoint_string(archive, "kind", kTrainingCheckpointKind);
  write_checkpoint_string(archive, "architecture", options_.architecture());
  write_checkpoint_string(archive, "resolved_config", options_.resolved_config());

  torch::serialize::OutputArchive model;
  for (const auto& p : task_->module().named_parameters())
    model.write(p.key(), p.value());
  for (const auto& b : task_->module().named_buffers())
    model.write(b.key(), b.value(), true);
  archive.write("model", model);
  torch::serialize::OutputArchive optimizer;
  optimizer_->save(optimizer);
  archive.write("optimizer", optimizer);

  nlohmann::json state;
  state["epoch"] = epoch_;
  state["step_in_epoch"] = step_in_epoch_;
  state["global_step"] = global_step_;
  state["seed"] = options_.seed();
  state["stop_requested"] = stop_requested_;
  state["stop_reason"] = stop_reason_;
  state["sums"] = sums_;
  state["samples"] = samples_;
  state["grad_norm_sum"] = grad_norm_sum_;
  state["elapsed_s"] = elapsed_s_;
  for (const auto& c : callbacks_)
    state["callbacks"][c->name()] = c->state();
  write_checkpoint_string(archive, "trainer_state", state.dump());

  atomic_write_with(path, [&](const fs::path& tmp) { archive.save_to(tmp.string()); });
}

void Trainer::load_checkpoint(const fs::path& path) {
  reading_checkpoint(path, [&] {
    auto archive = open_checkpoint(path, options_.architecture());
    read_checkpoint_weights(archive, path, task_->module());
    torch::serialize::InputArchive optimizer;
    archive.read("optimizer", optimizer);
    optimizer_->load(optimizer);

    const auto state =
        nlohmann::json::parse(read_checkpoint_string(archive, "trainer_state", path));
    epoch_ = state.at("epoch");
    step_in_epoch_ = state.at("step_in_epoch");
    global_step_ = state.at("global_step");
    stop_requested_ = state.at("stop_requested");
    stop_reason_ = state.at("stop_reason");
    sums_ = state.at("sums").get<std::map<std::string, double>>();
    samples_ = state.at("samples");
    grad_norm_sum_ = state.at("grad_norm_sum");
    elapsed_s_ = state.at("elapsed_s");
    if (epoch_ < 0 || step_in_epoch_ < 0 || global_step_ < 0) {
      throw DataError(path.string() + ": checkpoint state is damaged: negative epoch or step");
    }
    for (auto& c : callbacks_) {
      if (state.contains("callbacks") && state["callbacks"].contains(c->name())) {
        c->load_state(state["callbacks"][c->name()]);
      }
    }
  });
  spdlog::info("resumed from {} at epoch {} step {}{}", path.string(), epoch_, step_in_epoch_,
               stop_requested_ ? " (the run had already stopped: " + stop_reason_ + ")" : "");
}

}  // namespace wmfc

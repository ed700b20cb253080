#include "training/tokenizer_task.h"

#include <cmath>
#include <numeric>
#include <sstream>

#include "core/errors.h"
#include "core/progress.h"
#include "core/tensor.h"
#include "core/video.h"
#include "losses/ssim.h"

namespace wmfc {

void FrameDataset::add(const torch::Tensor& frames) {
  const auto v = static_cast<std::int32_t>(videos_.size());
  for (std::int64_t t = 0; t < frames.size(0); ++t)
    index_.emplace_back(v, static_cast<std::int32_t>(t));
  videos_.push_back(frames);
}

Batch FrameDataset::collate(const std::vector<std::int64_t>& indices) const {
  std::vector<torch::Tensor> frames;
  frames.reserve(indices.size());
  for (const auto i : indices) {
    const auto [v, t] = index_.at(static_cast<std::size_t>(i));
    frames.push_back(videos_[static_cast<std::size_t>(v)][t]);
  }
  Batch batch;
  batch.size = static_cast<std::int64_t>(indices.size());
  batch.tensors["x"] = bytes_to_unit(torch::stack(frames));
  return batch;
}

FrameDataset load_frame_dataset(const std::vector<const ManifestEntry*>& entries,
                                const DataOptions& data, int frame_stride) {
  FrameDataset dataset;
  Progress progress("decoding frames", static_cast<std::int64_t>(entries.size()), "videos");
  for (const ManifestEntry* entry : entries) {
    VideoReadOptions read = data.read_options();
    read.fps = entry->fps;
    read.topic = entry->topic;
    const auto frames = frames_to_bytes(read_video(entry->path, read).frames);
    const auto kept = frames.slice(0, 0, frames.size(0), std::max(1, frame_stride)).contiguous();
    dataset.add(kept);
    progress.advance();
  }
  return dataset;
}

TokenizerTask::TokenizerTask(NativeAutoencoder model, ReconstructionLossOptions loss,
                             FrameDataset train, FrameDataset val)
    : model_(std::move(model)),
      loss_(ReconstructionLoss(loss)),
      train_(std::move(train)),
      val_(std::move(val)) {}

std::int64_t TokenizerTask::size(Phase phase) const {
  return phase == Phase::kTrain ? train_.size() : val_.size();
}

Batch TokenizerTask::load(Phase phase, const std::vector<std::int64_t>& indices) const {
  return (phase == Phase::kTrain ? train_ : val_).collate(indices);
}

StepLoss TokenizerTask::loss(const Batch& batch, Phase /*phase*/) {
  const torch::Tensor x = batch.at("x").to(device_);
  const torch::Tensor reconstruction = model_->forward(x).reconstruction;
  const auto terms = loss_->terms(reconstruction, {x}, {whole_image(x.size(2), x.size(3))});
  StepLoss step;
  step.total = terms.loss.mean();
  const torch::Tensor mse = terms.mse.mean().detach();
  step.terms["mse"] = mse;
  step.terms["ssim"] = terms.ssim.mean().detach();
  step.terms["psnr_db"] = -10.0 * torch::log10(mse.clamp_min(1e-12));
  return step;
}

std::string TokenizerTask::describe() const {
  std::ostringstream s;
  s << "native tokenizer " << model_->options.to_json() << ", " << train_.size() << " train / "
    << val_.size() << " val frames; loss " << loss_->options().mse_weight() << "·MSE + "
    << loss_->options().ssim_weight() << "·(1 − SSIM)";
  return s.str();
}

void TokenizerTask::to(torch::Device device) {
  device_ = device;
  model_->to(device);
}

ReconstructionQuality reconstruction_quality(Tokenizer& tokenizer, const FrameDataset& frames,
                                             std::int64_t batch_size) {
  torch::NoGradGuard no_grad;
  ReconstructionQuality q;
  double psnr_sum = 0;
  double ssim_sum = 0;
  std::vector<std::int64_t> order(static_cast<std::size_t>(frames.size()));
  std::iota(order.begin(), order.end(), 0);
  for (std::size_t begin = 0; begin < order.size(); begin += static_cast<std::size_t>(batch_size)) {
    const auto end = std::min(order.size(), begin + static_cast<std::size_t>(batch_size));
    const Batch batch = frames.collate(
        {order.begin() + static_cast<long>(begin), order.begin() + static_cast<long>(end)});
    const torch::Tensor x = batch.at("x").to(tokenizer.device());
    const torch::Tensor y = tokenizer.decode(tokenizer.encode(x)).clamp(-1, 1);
    const torch::Tensor x01 = (x + 1) / 2;
    const torch::Tensor y01 = (y + 1) / 2;
    const torch::Tensor mse = (x01 - y01).pow(2).flatten(1).mean(1).clamp_min(1e-12);
    psnr_sum += (-10.0 * torch::log10(mse)).sum().item<double>();
    ssim_sum += ssim(y01, x01).sum().item<double>();
    q.frames += batch.size;
  }
  if (q.frames > 0) {
    q.psnr_db = psnr_sum / static_cast<double>(q.frames);
    q.ssim = ssim_sum / static_cast<double>(q.frames);
  }
  return q;
}

}  // namespace wmfc

// Training the native tokenizer (`wmfc tokenizer train`) on unlabelled frames: the autoencoder
// reconstructs each frame; the loss is the reconstruction loss of DESIGN §4 (w_mse·MSE +
// w_ssim·(1 − SSIM) on [0,1] images). After training, the best weights are exported as the frozen
// tokenizer checkpoint that every other command loads.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "core/manifest.h"
#include "losses/reconstruction.h"
#include "models/data_options.h"
#include "models/native_tokenizer.h"
#include "training/task.h"

namespace wmfc {

// Frames of a set of videos in memory, uint8. Batch tensor "x": [B,3,H,W] in [-1,1].
class FrameDataset {
 public:
  void add(const torch::Tensor& frames);  // [T,3,H,W] uint8
  std::int64_t size() const { return static_cast<std::int64_t>(index_.size()); }
  Batch collate(const std::vector<std::int64_t>& indices) const;

 private:
  std::vector<torch::Tensor> videos_;
  std::vector<std::pair<std::int32_t, std::int32_t>> index_;  // (video, frame)
};

// Decodes `entries` at the model resolution (every `frame_stride`-th kept frame).
FrameDataset load_frame_dataset(const std::vector<const ManifestEntry*>& entries,
                                const DataOptions& data, int frame_stride = 1);

class TokenizerTask : public TrainingTask {
 public:
  TokenizerTask(NativeAutoencoder model, ReconstructionLossOptions loss, FrameDataset train,
                FrameDataset val);

  torch::nn::Module& module() override { return *model_; }
  std::int64_t size(Phase phase) const override;
  Batch load(Phase phase, const std::vector<std::int64_t>& indices) const override;
  StepLoss loss(const Batch& batch, Phase phase) override;
  std::string describe() const override;
  void to(torch::Device device) override;

  NativeAutoencoder& model() { return model_; }

 private:
  NativeAutoencoder model_;
  ReconstructionLoss loss_;
  FrameDataset train_;
  FrameDataset val_;
  torch::Device device_ = torch::kCPU;
};

// Reconstruction quality of a tokenizer on frames: mean PSNR (dB, on [0,1] images) and SSIM.
struct ReconstructionQuality {
  double psnr_db = 0.0;
  double ssim = 0.0;
  std::int64_t frames = 0;
};
ReconstructionQuality reconstruction_quality(Tokenizer& tokenizer, const FrameDataset& frames,
                                             std::int64_t batch_size = 32);

}  // namespace wmfc

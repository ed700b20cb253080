// The `native` tokenizer backend (DESIGN §4, docs/models.md):
//   encoder: [B,3,H,W] → Haar (2 levels) [B,48,H/4,W/4] → conv3x3 → stage 0 (residual blocks)
//            → 2x2/2 conv → stage 1 → 2x2/2 conv → stage 2 → SiLU → conv3x3 → [B,C,H/16,W/16]
//   decoder: the mirror image, with 1x1 conv + pixel shuffle for upsampling and the inverse Haar
//            transform at the end.
// NativeAutoencoder is the trainable module (`wmfc tokenizer train`); NativeTokenizer wraps a
// trained one behind the frozen Tokenizer interface. Checkpoints are versioned and carry the
// architecture, so a checkpoint of another architecture is refused instead of half-loaded.
#pragma once

#include <torch/torch.h>

#include <mutex>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "models/tokenizer.h"

namespace wmfc {

class Section;

// Haar levels of the patcher (each halves H and W) and residual stages after it (each but the
// first halves them again): 2^2 · 2^2 = 16 = kTokenizerStride.
constexpr std::int64_t kHaarLevels = 2;
constexpr std::int64_t kNativeStages = 3;

struct NativeAutoencoderOptions {
  TORCH_ARG(std::int64_t, latent_channels) = 16;
  // Channels of the stages at H/4, H/8 and H/16.
  TORCH_ARG(std::vector<std::int64_t>, widths) = std::vector<std::int64_t>{48, 96, 192};
  // Residual blocks per stage in the encoder; the decoder mirrors them.
  TORCH_ARG(std::vector<std::int64_t>, blocks) = std::vector<std::int64_t>{1, 1, 2};

 public:
  bool operator==(const NativeAutoencoderOptions& other) const;
  bool operator!=(const NativeAutoencoderOptions& other) const { return !(*this == other); }
  // Canonical JSON, stored in checkpoints and hashed: {"blocks":[1,1,2],"latent_channels":16,...}
  std::string to_json() const;
  // Inverse of to_json; DataError naming `origin` when the text is not such a description.
  static NativeAutoencoderOptions from_json(const std::string& json, const std::string& origin);
};

// Reads the `tokenizer.native` section: latent_channels, widths (3 entries), blocks (3 entries).
NativeAutoencoderOptions native_autoencoder_options_from(const Section& section);

class NativeEncoderImpl : public torch::nn::Module {
 public:
  explicit NativeEncoderImpl(const NativeAutoencoderOptions& options);
  // images [B,3,H,W] in [-1,1], H and W multiples of 16 → latents [B,C,H/16,W/16].
  torch::Tensor forward(const torch::Tensor& images);
  // Outputs of the first `count` of the three stages: [B,w0,H/4,W/4], [B,w1,H/8,W/8],
  // [B,w2,H/16,W/16]; the encoder stops after the last one. H, W multiples of
  // native_feature_multiple(count).
  std::vector<torch::Tensor> features(const torch::Tensor& images,
                                      std::int64_t count = kNativeStages);
  // features() from the images' Haar coefficients haar_forward(images, 2), [B,48,H/4,W/4].
  std::vector<torch::Tensor> coefficient_features(const torch::Tensor& coefficients,
                                                  std::int64_t count);

  NativeAutoencoderOptions options;
  torch::nn::Conv2d conv_in{nullptr};
  torch::nn::ModuleList stages{nullptr};       // stage s: Sequential of ResidualBlock(widths[s])
  torch::nn::ModuleList downsamples{nullptr};  // s → s+1: 2x2 convolution, stride 2
  torch::nn::Conv2d conv_out{nullptr};

 private:
  torch::Tensor trunk(const torch::Tensor& coefficients, std::int64_t count,
                      std::vector<torch::Tensor>* features);
};
TORCH_MODULE(NativeEncoder);

// The size multiple the first `count` encoder stages need: 4 (the Haar patcher), doubled by
// each downsampling before the last stage asked for: 4, 8, 16.
std::int64_t native_feature_multiple(std::int64_t count);

class NativeDecoderImpl : public torch::nn::Module {
 public:
  explicit NativeDecoderImpl(const NativeAutoencoderOptions& options);
  // latents [B,C,h,w] → images [B,3,16h,16w] (not clamped).
  torch::Tensor forward(const torch::Tensor& latents);
  // The Haar coefficients of those images, [B,48,4h,4w] in the network's dtype and memory order:
  // forward() is haar_inverse(coefficients(latents)).
  torch::Tensor coefficients(const torch::Tensor& latents);

  NativeAutoencoderOptions options;
  torch::nn::Conv2d conv_in{nullptr};
  torch::nn::ModuleList stages{nullptr};  // stage s at widths[s], run deepest first
  torch::nn::ModuleList upsamples{
      nullptr};  // s+1 → s: 1x1 convolution to 4·widths[s], pixel shuffle
  torch::nn::Conv2d conv_out{nullptr};
};
TORCH_MODULE(NativeDecoder);

struct AutoencoderOutput {
  torch::Tensor latents;         // [B,C,H/16,W/16]
  torch::Tensor reconstruction;  // [B,3,H,W], not clamped
};

// The trainable native autoencoder. Seed torch before constructing it for reproducible weights.
class NativeAutoencoderImpl : public torch::nn::Module {
 public:
  explicit NativeAutoencoderImpl(const NativeAutoencoderOptions& options = {});
  torch::Tensor encode(const torch::Tensor& images) { return encoder(images); }
  torch::Tensor decode(const torch::Tensor& latents) { return decoder(latents); }
  AutoencoderOutput forward(const torch::Tensor& images);

  NativeAutoencoderOptions options;
  NativeEncoder encoder{nullptr};
  NativeDecoder decoder{nullptr};
};
TORCH_MODULE(NativeAutoencoder);

// Hash of backend, architecture and every parameter and buffer (names, shapes, fp32 bytes).
std::string native_content_hash(const NativeAutoencoder& model);

// ---- checkpoints ------------------------------------------------------------------------------
// A LibTorch archive holding: kind "wmfc-tokenizer", format_version, backend "native",
// architecture (NativeAutoencoderOptions::to_json), content_hash, metadata (free text, e.g. the
// training run that produced it) and the weights under "model".
constexpr int kTokenizerCheckpointVersion = 1;

struct TokenizerCheckpointInfo {
  int format_version = 0;
  std::string backend;
  NativeAutoencoderOptions architecture;
  std::string content_hash;
  std::string metadata;
};

// Writes `model` atomically to `file` (parent folders are created).
void save_native_tokenizer(const NativeAutoencoder& model, const std::filesystem::path& file,
                           const std::string& metadata = "");
// Reads the header of a checkpoint without loading weights. DataError naming the file when it is
// missing, unreadable, not a wmfc tokenizer checkpoint, or of a newer format version.
TokenizerCheckpointInfo read_tokenizer_checkpoint_info(const std::filesystem::path& file);
// Loads the weights. Refuses (DataError naming the file and both architectures) a checkpoint whose
// architecture differs from `expected`, and one whose weights do not match their recorded hash.
NativeAutoencoder load_native_autoencoder(const std::filesystem::path& file,
                                          const NativeAutoencoderOptions& expected);

// ---- the frozen tokenizer -----------------------------------------------------------------------
class NativeTokenizer final : public Tokenizer {
 public:
  // Takes `model` and freezes it: eval() mode, requires_grad(false) on every parameter.
  explicit NativeTokenizer(NativeAutoencoder model);

  torch::Tensor encode(const torch::Tensor& images) override;
  torch::Tensor decode(const torch::Tensor& latents) override;
  // kBFloat16: a bfloat16 copy of the decoder, made on first use; the Haar inverse runs in
  // float32 either way.
  torch::Tensor decode_values(const torch::Tensor& latents, InferencePrecision precision) override;
  std::vector<torch::Tensor> encoder_features(const torch::Tensor& images,
                                              std::int64_t stages) override;
  // kBFloat16: a bfloat16 copy of the encoder, made on first use, from float32 Haar coefficients.
  std::vector<torch::Tensor> encoder_feature_values(const torch::Tensor& images,
                                                    std::int64_t stages,
                                                    InferencePrecision precision) override;
  std::int64_t encoder_stages() const override { return kNativeStages; }
  std::int64_t feature_multiple(std::int64_t stages) const override {
    return native_feature_multiple(stages);
  }
  LatentShape latent_shape(std::int64_t height, std::int64_t width) const override;
  std::string content_hash() const override { return hash_; }
  std::string backend() const override { return "native"; }
  std::string description() const override;
  torch::Device device() const override { return device_; }
  void to(torch::Device device) override;

  const NativeAutoencoder& model() const { return model_; }

 private:
  NativeAutoencoder model_;
  std::string hash_;
  torch::Device device_ = torch::kCPU;
  // `slot`, the bfloat16 copy of `source`, made under the mutex on first use.
  template <typename Holder>
  Holder bfloat16_network(Holder& slot, const Holder& source);

  std::mutex bfloat16_mutex_;
  NativeDecoder bfloat16_decoder_{nullptr};  // null until a bfloat16 decode asks for it
  NativeEncoder bfloat16_encoder_{nullptr};  // null until bfloat16 features are asked for
};

}  // namespace wmfc

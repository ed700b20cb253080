// The frozen video tokenizer (DESIGN §4): images ↔ latents at 1/16 resolution.
//
// Backends implement this interface: `native` (Haar patching + residual conv autoencoder, trained
// once by `wmfc tokenizer train`, models/native_tokenizer.h) and `cosmos` (a port of
// Cosmos-0.1-Tokenizer-CI16x16; not available in this build, see docs/models.md). Build one from
// configuration with load_tokenizer (models/tokenizer_factory.h).
//
// A loaded tokenizer is frozen: eval() mode and no trainable parameters. Gradients still flow
// through encode/decode to their *inputs* (the world model trains through the frozen decoder);
// callers that only need values wrap calls in torch::NoGradGuard.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace wmfc {

// The tokenizer's spatial downsampling factor: latents are at H/16 x W/16.
constexpr std::int64_t kTokenizerStride = 16;

// The arithmetic of the tokenizer where no gradient is needed: the decode and the perceptual
// features of scoring (calibration.tokenizer_precision, docs/models.md). bfloat16 runs bfloat16
// copies of the networks, several times faster where the CPU computes bfloat16 natively (AMX,
// AVX-512 BF16), at about 1e-2 relative error per value.
enum class InferencePrecision { kFloat32, kBFloat16 };
const char* to_string(InferencePrecision precision);

struct LatentShape {
  std::int64_t channels = 0;
  std::int64_t height = 0;
  std::int64_t width = 0;
};

class Tokenizer {
 public:
  virtual ~Tokenizer() = default;

  // images [B,3,H,W] in [-1,1], H and W divisible by 16 → latents [B,C,H/16,W/16].
  // Throws DataError naming the size when H or W is not divisible by 16.
  virtual torch::Tensor encode(const torch::Tensor& images) = 0;
  // latents [B,C,h,w] → images [B,3,16h,16w] in [-1,1] (not clamped).
  virtual torch::Tensor decode(const torch::Tensor& latents) = 0;
  // decode() for values only (no gradient) in `precision`; the result is float32 either way.
  // Safe to call from several threads at once.
  virtual torch::Tensor decode_values(const torch::Tensor& latents,
                                      InferencePrecision precision) = 0;
  // Feature maps of the encoder's first `stages` stages (1 ≤ stages ≤ encoder_stages()), shallow
  // to deep, for the `tokenizer` perceptual loss; the encoder stops after the last one. H and W
  // must be multiples of feature_multiple(stages) (only the full encoder needs 16), else
  // DataError naming the size.
  virtual std::vector<torch::Tensor> encoder_features(const torch::Tensor& images,
                                                      std::int64_t stages) = 0;
  // encoder_features() for values only (no gradient) in `precision`; float32 maps either way.
  // Safe to call from several threads at once.
  virtual std::vector<torch::Tensor> encoder_feature_values(const torch::Tensor& images,
                                                            std::int64_t stages,
                                                            InferencePrecision precision) = 0;
  virtual std::int64_t encoder_stages() const = 0;
  virtual std::int64_t feature_multiple(std::int64_t stages) const = 0;

  virtual LatentShape latent_shape(std::int64_t height, std::int64_t width) const = 0;
  // Content hash of the weights and architecture (16 hex digits): keys latent caches, provenance.
  virtual std::string content_hash() const = 0;
  // "native" or "cosmos"; named in every log and report.
  virtual std::string backend() const = 0;
  // One line for logs: backend, architecture, hash.
  virtual std::string description() const = 0;
  virtual torch::Device device() const = 0;
  virtual void to(torch::Device device) = 0;
};

// Input checks shared by the backends; `who` names the caller in the message.
// images must be [B,3,H,W] with H and W multiples of `multiple` (16 for encode), else DataError:
//   "<who>: image size 100x64 (width x height) is not divisible by 16; use a resolution whose
//    width and height are multiples of 16, e.g. 96x64"
void check_tokenizer_images(const torch::Tensor& images, const std::string& who,
                            std::int64_t multiple = kTokenizerStride);
// The same size rule for a bare (height, width).
void check_tokenizer_size(std::int64_t height, std::int64_t width, const std::string& who,
                          std::int64_t multiple = kTokenizerStride);
// latents must be [B,channels,h,w], else DataError naming the shape that arrived.
void check_tokenizer_latents(const torch::Tensor& latents, std::int64_t channels,
                             const std::string& who);

}  // namespace wmfc

// The `cosmos` tokenizer backend (DESIGN §4, docs/models.md): Cosmos-0.1-Tokenizer-CI16x16
// (models/cosmos_modules.h) behind the frozen Tokenizer interface, with NVIDIA's weights from
// the file scripts/convert_cosmos.py writes:
//
//   a tensor file (models/tensor_file.h), every tensor F32 (F16 and BF16 are read too, exactly;
//   the test fixtures store bfloat16 weights so), named as the reference's state dict
//   (encoder.*, quant_conv.*, post_quant_conv.*, decoder.*; no patcher buffers), metadata
//     format          "wmfc-cosmos-weights"
//     format_version  "1"
//     architecture    CosmosOptions::to_json (CI16x16 unless a test writes a reduced one)
//     source          free text: what the weights were converted from
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <string>

#include "models/cosmos_modules.h"
#include "models/tokenizer.h"

namespace wmfc {

constexpr int kCosmosWeightsVersion = 1;

// Writes the model's parameters (float32) with the metadata above, atomically.
void save_cosmos_weights(const CosmosAutoencoder& model, const std::filesystem::path& file,
                         const std::string& source = "");

// Reads a weights file into a model of the architecture it records. Strict: every parameter of
// that architecture must be in the file with its shape, and nothing else may be. DataError
// naming the file and the first mismatch in the model's order, e.g.
//   "w.safetensors: Cosmos weights do not fit Cosmos-0.1-Tokenizer-CI16x16: tensor
//    'encoder.conv_in.weight' has shape [128, 12, 3, 3], expected [128, 48, 3, 3]"
// and when the file is missing, not such a file, or of a newer format version.
CosmosAutoencoder load_cosmos_weights(const std::filesystem::path& file);

// Copies `tensors` into `model` under the same strictness ("<origin>: ..." in the message).
void load_cosmos_state(CosmosAutoencoder& model,
                       const std::map<std::string, torch::Tensor>& tensors,
                       const std::string& origin);

// "Cosmos-0.1-Tokenizer-CI16x16" for the default options, else "Cosmos continuous image
// tokenizer <json>" (a reduced test configuration).
std::string cosmos_architecture_name(const CosmosOptions& options);

// Hash of backend, architecture and every parameter (names, shapes, fp32 bytes).
std::string cosmos_content_hash(const CosmosAutoencoder& model);

class CosmosTokenizer final : public Tokenizer {
 public:
  // Takes `model` and freezes it: eval() mode, requires_grad(false) on every parameter.
  explicit CosmosTokenizer(CosmosAutoencoder model);

  torch::Tensor encode(const torch::Tensor& images) override;
  torch::Tensor decode(const torch::Tensor& latents) override;
  // kBFloat16: a bfloat16 copy of the decoder, made on first use; the inverse Haar transform
  // runs in float32 either way.
  torch::Tensor decode_values(const torch::Tensor& latents, InferencePrecision precision) override;
  // Stage L: the encoder's level-L blocks (256, 512, 512 channels at H/4, H/8, H/16 for CI16x16).
  std::vector<torch::Tensor> encoder_features(const torch::Tensor& images,
                                              std::int64_t stages) override;
  std::vector<torch::Tensor> encoder_feature_values(const torch::Tensor& images,
                                                    std::int64_t stages,
                                                    InferencePrecision precision) override;
  std::int64_t encoder_stages() const override;
  std::int64_t feature_multiple(std::int64_t stages) const override;
  LatentShape latent_shape(std::int64_t height, std::int64_t width) const override;
  std::string content_hash() const override { return hash_; }
  std::string backend() const override { return "cosmos"; }
  std::string description() const override;
  torch::Device device() const override { return device_; }
  void to(torch::Device device) override;

  const CosmosAutoencoder& model() const { return model_; }

 private:
  void check_stages(std::int64_t stages) const;
  // The bfloat16 copy of the model, made under the mutex on first use.
  CosmosAutoencoder bfloat16_model();

  CosmosAutoencoder model_;
  std::string hash_;
  torch::Device device_ = torch::kCPU;
  std::mutex bfloat16_mutex_;
  CosmosAutoencoder bfloat16_model_{nullptr};  // null until bfloat16 values are asked for
};

}  // namespace wmfc

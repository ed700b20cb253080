#include "models/cosmos_tokenizer.h"

#include <algorithm>

#include "core/artifacts.h"
#include "core/errors.h"
#include "models/blocks.h"
#include "models/tensor_file.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

constexpr const char* kCosmosWeightsFormat = "wmfc-cosmos-weights";

std::string cosmos_shape_text(torch::IntArrayRef sizes) {
  return c10::str(sizes);
}

}  // namespace

std::string cosmos_architecture_name(const CosmosOptions& options) {
  if (options == CosmosOptions()) return "Cosmos-0.1-Tokenizer-CI16x16";
  return "Cosmos continuous image tokenizer " + options.to_json();
}

std::string cosmos_content_hash(const CosmosAutoencoder& model) {
  return module_content_hash("cosmos|" + model->options.to_json(), *model);
}

// ---- weights files ------------------------------------------------------------------------------

void save_cosmos_weights(const CosmosAutoencoder& model, const fs::path& file,
                         const std::string& source) {
  TensorFile content;
  for (const auto& p : model->named_parameters())
    content.tensors[p.key()] = p.value().detach().to(torch::kCPU, torch::kFloat32);
  content.metadata = {{"format", kCosmosWeightsFormat},
                      {"format_version", std::to_string(kCosmosWeightsVersion)},
                      {"architecture", model->options.to_json()},
                      {"source", source}};
  write_tensor_file(file, content);
}

void load_cosmos_state(CosmosAutoencoder& model,
                       const std::map<std::string, torch::Tensor>& tensors,
                       const std::string& origin) {
  const std::string where =
      origin + ": Cosmos weights do not fit " + cosmos_architecture_name(model->options) + ": ";
  torch::NoGradGuard no_grad;
  auto parameters = model->named_parameters();
  for (auto& p : parameters) {
    const auto found = tensors.find(p.key());
    if (found == tensors.end()) throw DataError(where + "tensor '" + p.key() + "' is missing");
    if (found->second.sizes() != p.value().sizes()) {
      throw DataError(where + "tensor '" + p.key() + "' has shape " +
                      cosmos_shape_text(found->second.sizes()) + ", expected " +
                      cosmos_shape_text(p.value().sizes()));
    }
  }
  for (const auto& [name, tensor] : tensors) {
    if (!parameters.contains(name)) {
      throw DataError(where + "unexpected tensor '" + name + "' (shape " +
                      cosmos_shape_text(tensor.sizes()) + ")");
    }
  }
  for (auto& p : parameters)
    p.value().copy_(tensors.at(p.key()));
}

CosmosAutoencoder load_cosmos_weights(const fs::path& file) {
  if (!fs::exists(file)) {
    throw DataError(file.string() +
                    ": Cosmos weights file not found (write it from NVIDIA's encoder.jit and "
                    "decoder.jit with scripts/convert_cosmos.py, docs/models.md)");
  }
  const TensorFile content = read_tensor_file(file);
  auto meta = [&](const std::string& key) {
    const auto it = content.metadata.find(key);
    if (it == content.metadata.end()) {
      throw DataError(file.string() + ": not a wmfc Cosmos weights file (no metadata '" + key +
                      "'; write it with scripts/convert_cosmos.py)");
    }
    return it->second;
  };
  if (meta("format") != kCosmosWeightsFormat) {
    throw DataError(file.string() + ": not a wmfc Cosmos weights file (format '" + meta("format") +
                    "', expected '" + kCosmosWeightsFormat + "')");
  }
  int version = 0;
  try {
    version = std::stoi(meta("format_version"));
  } catch (const std::exception&) {
    throw DataError(file.string() + ": Cosmos weights format_version '" + meta("format_version") +
                    "' is not an integer");
  }
  check_format_version(file, "Cosmos weights", version, kCosmosWeightsVersion);
  CosmosAutoencoder model(CosmosOptions::from_json(meta("architecture"), file.string()));
  for (const auto& [name, tensor] : content.tensors) {
    if (tensor.scalar_type() == torch::kFloat64) {  // float32 cannot hold it: refuse, not round
      throw DataError(file.string() + ": Cosmos weights must be F32 (or F16/BF16), tensor '" +
                      name + "' is F64");
    }
  }
  load_cosmos_state(model, content.tensors, file.string());
  return model;
}

// ---- CosmosTokenizer ----------------------------------------------------------------------------

CosmosTokenizer::CosmosTokenizer(CosmosAutoencoder model) : model_(std::move(model)) {
  model_->eval();
  for (auto& p : model_->parameters())
    p.set_requires_grad(false);
  hash_ = cosmos_content_hash(model_);
  device_ = model_->parameters().front().device();
}

torch::Tensor CosmosTokenizer::encode(const torch::Tensor& images) {
  check_tokenizer_images(images, "cosmos tokenizer");
  return model_->encode(images);
}

torch::Tensor CosmosTokenizer::decode(const torch::Tensor& latents) {
  check_tokenizer_latents(latents, model_->options.latent_channels(), "cosmos tokenizer");
  return model_->decode(latents);
}

torch::Tensor CosmosTokenizer::decode_values(const torch::Tensor& latents,
                                             InferencePrecision precision) {
  check_tokenizer_latents(latents, model_->options.latent_channels(), "cosmos tokenizer");
  torch::NoGradGuard no_grad;
  if (precision == InferencePrecision::kFloat32) return model_->decode(latents);
  CosmosAutoencoder model = bfloat16_model();
  return cosmos_unpatch(model->decode_coefficients(latents.to(torch::kBFloat16)));
}

CosmosAutoencoder CosmosTokenizer::bfloat16_model() {
  const std::lock_guard<std::mutex> lock(bfloat16_mutex_);
  if (!bfloat16_model_) bfloat16_model_ = bfloat16_copy(model_, device_);
  return bfloat16_model_;
}

std::int64_t CosmosTokenizer::encoder_stages() const {
  return static_cast<std::int64_t>(model_->options.channels_mult().size());
}

void CosmosTokenizer::check_stages(std::int64_t stages) const {
  if (stages < 1 || stages > encoder_stages()) {
    throw RuntimeError("cosmos encoder: the number of feature stages must be in 1.." +
                       std::to_string(encoder_stages()) + ", got " + std::to_string(stages));
  }
}

std::int64_t CosmosTokenizer::feature_multiple(std::int64_t stages) const {
  check_stages(stages);
  return std::int64_t{4} << std::min(stages - 1, kCosmosResamplings);
}

std::vector<torch::Tensor> CosmosTokenizer::encoder_features(const torch::Tensor& images,
                                                             std::int64_t stages) {
  check_tokenizer_images(images, "cosmos tokenizer features", feature_multiple(stages));
  return model_->encoder->features(cosmos_patch(images), stages);
}

std::vector<torch::Tensor> CosmosTokenizer::encoder_feature_values(const torch::Tensor& images,
                                                                   std::int64_t stages,
                                                                   InferencePrecision precision) {
  check_tokenizer_images(images, "cosmos tokenizer features", feature_multiple(stages));
  torch::NoGradGuard no_grad;
  if (precision == InferencePrecision::kFloat32) {
    return model_->encoder->features(cosmos_patch(images), stages);
  }
  CosmosAutoencoder model = bfloat16_model();
  const torch::Tensor coefficients = cosmos_patch(images.to(torch::kFloat32));
  std::vector<torch::Tensor> features =
      model->encoder->features(coefficients.to(torch::kBFloat16), stages);
  for (auto& f : features)
    f = f.to(torch::kFloat32);
  return features;
}

LatentShape CosmosTokenizer::latent_shape(std::int64_t height, std::int64_t width) const {
  check_tokenizer_size(height, width, "cosmos tokenizer");
  return {model_->options.latent_channels(), height / kTokenizerStride, width / kTokenizerStride};
}

std::string CosmosTokenizer::description() const {
  return "cosmos tokenizer " + cosmos_architecture_name(model_->options) + " hash " + hash_;
}

void CosmosTokenizer::to(torch::Device device) {
  model_->to(device);
  device_ = device;
  const std::lock_guard<std::mutex> lock(bfloat16_mutex_);
  bfloat16_model_ = nullptr;  // made again, on the new device, when next needed
}

}  // namespace wmfc

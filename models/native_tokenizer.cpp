#include "models/native_tokenizer.h"

#include <nlohmann/json.hpp>

#include <sstream>

#include "core/artifacts.h"
#include "core/config.h"
#include "core/errors.h"
#include "models/archive.h"
#include "models/blocks.h"
#include "models/checkpoint.h"
#include "models/haar.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

constexpr const char* kCheckpointKind = "wmfc-tokenizer";
constexpr std::int64_t kPatchChannels = 3 << (2 * kHaarLevels);  // 48 Haar coefficients

std::string list_text(const std::vector<std::int64_t>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i)
    out += (i ? "," : "") + std::to_string(values[i]);
  return out + "]";
}

void validate(const NativeAutoencoderOptions& o) {
  auto fail = [&](const std::string& what) {
    throw RuntimeError("NativeAutoencoderOptions: " + what + " (got latent_channels=" +
                       std::to_string(o.latent_channels()) + " widths=" + list_text(o.widths()) +
                       " blocks=" + list_text(o.blocks()) + ")");
  };
  if (o.latent_channels() < 1) fail("latent_channels must be >= 1");
  if (static_cast<std::int64_t>(o.widths().size()) != kNativeStages) fail("widths needs 3 entries");
  if (static_cast<std::int64_t>(o.blocks().size()) != kNativeStages) fail("blocks needs 3 entries");
  for (auto w : o.widths()) {
    if (w < 1) fail("widths must be >= 1");
  }
  for (auto b : o.blocks()) {
    if (b < 0) fail("blocks must be >= 0");
  }
}

torch::nn::Sequential residual_stage(std::int64_t width, std::int64_t blocks) {
  torch::nn::Sequential stage;
  for (std::int64_t i = 0; i < blocks; ++i)
    stage->push_back(ResidualBlock(ResidualBlockOptions(width)));
  return stage;
}

void check_feature_stages(std::int64_t count) {
  if (count < 1 || count > kNativeStages) {
    throw RuntimeError("native encoder: the number of feature stages must be in 1.." +
                       std::to_string(kNativeStages) + ", got " + std::to_string(count));
  }
}

// Residual stage s (an empty stage, blocks = 0, is the identity).
torch::Tensor run_stage(const torch::nn::ModuleListImpl& stages, std::size_t s,
                        const torch::Tensor& x) {
  auto* stage = stages[s]->as<torch::nn::SequentialImpl>();
  return stage->is_empty() ? x : stage->forward(x);
}

std::string read_string(torch::serialize::InputArchive& archive, const std::string& key,
                        const fs::path& file) {
  return read_checkpoint_string(archive, key, file, "wmfc tokenizer checkpoint");
}

void open_archive(torch::serialize::InputArchive& archive, const fs::path& file) {
  if (!fs::exists(file)) {
    throw DataError(file.string() +
                    ": tokenizer checkpoint not found (train one with `wmfc tokenizer train`)");
  }
  load_checked_archive(archive, file, "not a readable wmfc tokenizer checkpoint");
}

TokenizerCheckpointInfo read_info(torch::serialize::InputArchive& archive, const fs::path& file) {
  if (read_string(archive, "kind", file) != kCheckpointKind) {
    throw DataError(file.string() + ": not a wmfc tokenizer checkpoint (kind is '" +
                    read_string(archive, "kind", file) + "')");
  }
  c10::IValue version;
  if (!archive.try_read("format_version", version) || !version.isInt()) {
    throw DataError(file.string() + ": tokenizer checkpoint has no format_version");
  }
  TokenizerCheckpointInfo info;
  info.format_version = static_cast<int>(version.toInt());
  check_format_version(file, "tokenizer checkpoint", info.format_version,
                       kTokenizerCheckpointVersion);
  info.backend = read_string(archive, "backend", file);
  if (info.backend != "native") {
    throw DataError(file.string() + ": tokenizer checkpoint of backend '" + info.backend +
                    "', expected 'native'");
  }
  info.architecture = NativeAutoencoderOptions::from_json(
      read_string(archive, "architecture", file), file.string());
  info.content_hash = read_string(archive, "content_hash", file);
  info.metadata = read_string(archive, "metadata", file);
  return info;
}

}  // namespace

// ---- options ------------------------------------------------------------------------------------

bool NativeAutoencoderOptions::operator==(const NativeAutoencoderOptions& other) const {
  return latent_channels() == other.latent_channels() && widths() == other.widths() &&
         blocks() == other.blocks();
}

std::string NativeAutoencoderOptions::to_json() const {
  nlohmann::json j;  // keys are sorted: the text is canonical
  j["latent_channels"] = latent_channels();
  j["widths"] = widths();
  j["blocks"] = blocks();
  j["haar_levels"] = kHaarLevels;
  return j.dump();
}

NativeAutoencoderOptions NativeAutoencoderOptions::from_json(const std::string& json,
                                                             const std::string& origin) {
  try {
    const nlohmann::json j = nlohmann::json::parse(json);
    if (j.at("haar_levels").get<std::int64_t>() != kHaarLevels) {
      throw DataError(origin + ": architecture uses " + j.at("haar_levels").dump() +
                      " Haar levels, this wmfc supports " + std::to_string(kHaarLevels));
    }
    NativeAutoencoderOptions o;
    o.latent_channels(j.at("latent_channels").get<std::int64_t>());
    o.widths(j.at("widths").get<std::vector<std::int64_t>>());
    o.blocks(j.at("blocks").get<std::vector<std::int64_t>>());
    return o;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(origin + ": invalid native tokenizer architecture '" + json + "': " + e.what());
  }
}

NativeAutoencoderOptions native_autoencoder_options_from(const Section& s) {
  NativeAutoencoderOptions o;
  o.latent_channels(s.int_in_range("latent_channels", 16, 1, 1024));
  const auto widths = s.integers("widths", o.widths());
  const auto blocks = s.integers("blocks", o.blocks());
  if (static_cast<std::int64_t>(widths.size()) != kNativeStages) {
    s.fail("widths", "must list 3 widths (stages at H/4, H/8, H/16), got " + list_text(widths));
  }
  if (static_cast<std::int64_t>(blocks.size()) != kNativeStages) {
    s.fail("blocks",
           "must list 3 block counts (stages at H/4, H/8, H/16), got " + list_text(blocks));
  }
  for (auto w : widths) {
    if (w < 1 || w > 4096)
      s.fail("widths", "entries must be in [1, 4096], got " + list_text(widths));
  }
  for (auto b : blocks) {
    if (b < 0 || b > 64) s.fail("blocks", "entries must be in [0, 64], got " + list_text(blocks));
  }
  return o.widths(widths).blocks(blocks);
}

// ---- modules ------------------------------------------------------------------------------------

NativeEncoderImpl::NativeEncoderImpl(const NativeAutoencoderOptions& options_) : options(options_) {
  validate(options);
  const auto& w = options.widths();
  conv_in = register_module("conv_in", conv3x3(kPatchChannels, w[0]));
  stages = register_module("stages", torch::nn::ModuleList());
  downsamples = register_module("downsamples", torch::nn::ModuleList());
  for (std::int64_t s = 0; s < kNativeStages; ++s) {
    stages->push_back(residual_stage(w[s], options.blocks()[s]));
    if (s + 1 < kNativeStages) {
      // Non-overlapping 2x2 stride-2 convolution: a learned space-to-depth, 9/4x cheaper than a
      // strided 3x3; the residual blocks around it provide the spatial context.
      downsamples->push_back(
          torch::nn::Conv2d(torch::nn::Conv2dOptions(w[s], w[s + 1], 2).stride(2)));
    }
  }
  conv_out = register_module("conv_out", conv3x3(w[kNativeStages - 1], options.latent_channels()));
}

torch::Tensor NativeEncoderImpl::trunk(const torch::Tensor& coefficients, std::int64_t count,
                                       std::vector<torch::Tensor>* features) {
  torch::Tensor x = conv_in(channels_last(coefficients));
  for (std::int64_t s = 0; s < count; ++s) {
    if (s > 0) x = downsamples[s - 1]->as<torch::nn::Conv2dImpl>()->forward(x);
    x = run_stage(*stages, static_cast<std::size_t>(s), x);
    if (features) features->push_back(x);
  }
  return x;
}

torch::Tensor NativeEncoderImpl::forward(const torch::Tensor& images) {
  return conv_out(wmfc::silu(trunk(haar_forward(images, kHaarLevels), kNativeStages, nullptr)))
      .contiguous();
}

std::vector<torch::Tensor> NativeEncoderImpl::features(const torch::Tensor& images,
                                                       std::int64_t count) {
  return coefficient_features(haar_forward(images, kHaarLevels), count);
}

std::vector<torch::Tensor> NativeEncoderImpl::coefficient_features(
    const torch::Tensor& coefficients, std::int64_t count) {
  check_feature_stages(count);
  std::vector<torch::Tensor> out;
  trunk(coefficients, count, &out);
  return out;
}

std::int64_t native_feature_multiple(std::int64_t count) {
  check_feature_stages(count);
  return (std::int64_t{1} << kHaarLevels) << (count - 1);
}

NativeDecoderImpl::NativeDecoderImpl(const NativeAutoencoderOptions& options_) : options(options_) {
  validate(options);
  const auto& w = options.widths();
  conv_in = register_module("conv_in", conv3x3(options.latent_channels(), w[kNativeStages - 1]));
  stages = register_module("stages", torch::nn::ModuleList());
  upsamples = register_module("upsamples", torch::nn::ModuleList());
  for (std::int64_t s = 0; s < kNativeStages; ++s) {
    stages->push_back(residual_stage(w[s], options.blocks()[s]));
    if (s + 1 < kNativeStages) {
      // 1x1 convolution to 4x the channels + pixel shuffle = a 2x2 stride-2 transposed
      // convolution, but on the fast (oneDNN) convolution path.
      upsamples->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(w[s + 1], 4 * w[s], 1)));
    }
  }
  conv_out = register_module("conv_out", conv3x3(w[0], kPatchChannels));
}

torch::Tensor NativeDecoderImpl::forward(const torch::Tensor& latents) {
  return haar_inverse(coefficients(latents).contiguous(), kHaarLevels);
}

torch::Tensor NativeDecoderImpl::coefficients(const torch::Tensor& latents) {
  torch::Tensor x = conv_in(channels_last(latents));
  for (std::int64_t s = kNativeStages - 1; s >= 0; --s) {
    x = run_stage(*stages, static_cast<std::size_t>(s), x);
    if (s > 0) {
      x = upsamples[static_cast<std::size_t>(s - 1)]->as<torch::nn::Conv2dImpl>()->forward(x);
      x = channels_last(torch::pixel_shuffle(x, 2));
    }
  }
  return conv_out(wmfc::silu(x));
}

NativeAutoencoderImpl::NativeAutoencoderImpl(const NativeAutoencoderOptions& options_)
    : options(options_) {
  encoder = register_module("encoder", NativeEncoder(options));
  decoder = register_module("decoder", NativeDecoder(options));
}

AutoencoderOutput NativeAutoencoderImpl::forward(const torch::Tensor& images) {
  AutoencoderOutput out;
  out.latents = encoder(images);
  out.reconstruction = decoder(out.latents);
  return out;
}

std::string native_content_hash(const NativeAutoencoder& model) {
  return module_content_hash("native|" + model->options.to_json(), *model);
}

// ---- checkpoints --------------------------------------------------------------------------------

void save_native_tokenizer(const NativeAutoencoder& model, const fs::path& file,
                           const std::string& metadata) {
  torch::serialize::OutputArchive archive;
  archive.write("kind", c10::IValue(std::string(kCheckpointKind)));
  archive.write("format_version",
                c10::IValue(static_cast<std::int64_t>(kTokenizerCheckpointVersion)));
  archive.write("backend", c10::IValue(std::string("native")));
  archive.write("architecture", c10::IValue(model->options.to_json()));
  archive.write("content_hash", c10::IValue(native_content_hash(model)));
  archive.write("metadata", c10::IValue(metadata));
  torch::serialize::OutputArchive weights;
  model->save(weights);
  archive.write("model", weights);
  atomic_write_with(file, [&](const fs::path& tmp) { archive.save_to(tmp.string()); });
}

TokenizerCheckpointInfo read_tokenizer_checkpoint_info(const fs::path& file) {
  torch::serialize::InputArchive archive;
  open_archive(archive, file);
  return read_info(archive, file);
}

NativeAutoencoder load_native_autoencoder(const fs::path& file,
                                          const NativeAutoencoderOptions& expected) {
  torch::serialize::InputArchive archive;
  open_archive(archive, file);
  const TokenizerCheckpointInfo info = read_info(archive, file);
  if (info.architecture != expected) {
    throw DataError(file.string() + ": tokenizer checkpoint of another architecture: it holds " +
                    info.architecture.to_json() + ", the configuration asks for " +
                    expected.to_json() + " (tokenizer.native)");
  }
  NativeAutoencoder model(info.architecture);
  try {
    torch::serialize::InputArchive weights;
    archive.read("model", weights);
    model->load(weights);
  } catch (const c10::Error& e) {
    throw DataError(file.string() +
                    ": tokenizer checkpoint weights unreadable: " + e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw DataError(file.string() + ": tokenizer checkpoint weights unreadable: " + e.what());
  }
  const std::string hash = native_content_hash(model);
  if (hash != info.content_hash) {
    throw DataError(file.string() +
                    ": tokenizer weights do not match their recorded content hash (" + hash +
                    " vs " + info.content_hash + "): the file is corrupt or was edited");
  }
  return model;
}

// ---- NativeTokenizer
// ------------------------------------------------------------------------------

NativeTokenizer::NativeTokenizer(NativeAutoencoder model) : model_(std::move(model)) {
  model_->eval();
  for (auto& p : model_->parameters())
    p.set_requires_grad(false);
  hash_ = native_content_hash(model_);
  if (!model_->parameters().empty()) device_ = model_->parameters().front().device();
}

torch::Tensor NativeTokenizer::encode(const torch::Tensor& images) {
  check_tokenizer_images(images, "native tokenizer");
  return model_->encode(images);
}

torch::Tensor NativeTokenizer::decode(const torch::Tensor& latents) {
  check_tokenizer_latents(latents, model_->options.latent_channels(), "native tokenizer");
  return model_->decode(latents);
}

template <typename Holder>
Holder NativeTokenizer::bfloat16_network(Holder& slot, const Holder& source) {
  const std::lock_guard<std::mutex> lock(bfloat16_mutex_);
  if (!slot) slot = bfloat16_copy(source, device_);
  return slot;
}

torch::Tensor NativeTokenizer::decode_values(const torch::Tensor& latents,
                                             InferencePrecision precision) {
  check_tokenizer_latents(latents, model_->options.latent_channels(), "native tokenizer");
  torch::NoGradGuard no_grad;
  if (precision == InferencePrecision::kFloat32) {
    return haar_inverse_to_float(model_->decoder->coefficients(latents), kHaarLevels);
  }
  NativeDecoder decoder = bfloat16_network(bfloat16_decoder_, model_->decoder);
  return haar_inverse_to_float(decoder->coefficients(latents.to(torch::kBFloat16)), kHaarLevels);
}

std::vector<torch::Tensor> NativeTokenizer::encoder_features(const torch::Tensor& images,
                                                             std::int64_t stages) {
  check_tokenizer_images(images, "native tokenizer features", native_feature_multiple(stages));
  return model_->encoder->features(images, stages);
}

std::vector<torch::Tensor> NativeTokenizer::encoder_feature_values(const torch::Tensor& images,
                                                                   std::int64_t stages,
                                                                   InferencePrecision precision) {
  check_tokenizer_images(images, "native tokenizer features", native_feature_multiple(stages));
  torch::NoGradGuard no_grad;
  if (precision == InferencePrecision::kFloat32) return model_->encoder->features(images, stages);
  NativeEncoder encoder = bfloat16_network(bfloat16_encoder_, model_->encoder);
  const torch::Tensor coefficients = haar_forward(images.to(torch::kFloat32), kHaarLevels);
  std::vector<torch::Tensor> features =
      encoder->coefficient_features(coefficients.to(torch::kBFloat16), stages);
  for (auto& f : features)
    f = f.to(torch::kFloat32);
  return features;
}

LatentShape NativeTokenizer::latent_shape(std::int64_t height, std::int64_t width) const {
  check_tokenizer_size(height, width, "native tokenizer");
  return {model_->options.latent_channels(), height / kTokenizerStride, width / kTokenizerStride};
}

std::string NativeTokenizer::description() const {
  return "native tokenizer " + model_->options.to_json() + " hash " + hash_;
}

void NativeTokenizer::to(torch::Device device) {
  model_->to(device);
  device_ = device;
  const std::lock_guard<std::mutex> lock(bfloat16_mutex_);
  bfloat16_decoder_ = nullptr;  // both made again, on the new device, when next needed
  bfloat16_encoder_ = nullptr;
}

}  // namespace wmfc

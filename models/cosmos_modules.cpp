#include "models/cosmos_modules.h"

#include <nlohmann/json.hpp>

#include <cmath>

#include "core/errors.h"
#include "models/blocks.h"
#include "models/haar.h"
#include "models/tokenizer.h"

namespace wmfc {
namespace {

constexpr std::int64_t kCosmosColours = 3;
constexpr std::int64_t kCosmosPatchLevels = 2;  // patch_size 4
constexpr std::int64_t kCosmosPatchChannels = kCosmosColours << (2 * kCosmosPatchLevels);
constexpr std::int64_t kCosmosNormGroups = 32;
// The reference's Haar filter taps are 1/√2 held in float32 (its `wavelets` buffer), so a level
// of its patcher is haar_forward's level times 2·s²/2 = s² (not exactly 1/2), and a level of its
// unpatcher is haar_inverse's after scaling the coefficients by 4·s². Reproduced: the released
// weights were trained behind exactly this patcher.
constexpr double kCosmosTap = static_cast<double>(static_cast<float>(0.7071067811865476));
constexpr double kCosmosPatchScale = kCosmosTap * kCosmosTap * kCosmosTap * kCosmosTap;
constexpr double kCosmosUnpatchScale = 16 * kCosmosPatchScale;
constexpr double kCosmosNormEps = 1e-6;

void validate_cosmos(const CosmosOptions& o) {
  auto fail = [&](const std::string& what) {
    throw RuntimeError("CosmosOptions: " + what + " (got " + o.to_json() + ")");
  };
  if (o.channels() < 1) fail("channels must be >= 1");
  if (static_cast<std::int64_t>(o.channels_mult().size()) < kCosmosResamplings) {
    fail("channels_mult needs at least 2 entries (one per downsampling)");
  }
  for (auto m : o.channels_mult()) {
    if (m < 1 || (o.channels() * m) % kCosmosNormGroups != 0) {
      fail("every channels·channels_mult entry must be a positive multiple of 32 (GroupNorm)");
    }
  }
  if (o.num_res_blocks() < 1) fail("num_res_blocks must be >= 1");
  if (o.z_channels() < 1 || o.latent_channels() < 1)
    fail("z_channels, latent_channels must be >= 1");
}

torch::nn::GroupNorm cosmos_group_norm(std::int64_t channels) {
  return torch::nn::GroupNorm(
      torch::nn::GroupNormOptions(kCosmosNormGroups, channels).eps(kCosmosNormEps));
}

torch::nn::Conv2d cosmos_conv1x1(std::int64_t in, std::int64_t out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1));
}

// SiLU(GroupNorm(x)): the normalise-then-activate pair of every block.
torch::Tensor norm_silu(torch::nn::GroupNorm& norm, const torch::Tensor& x) {
  return wmfc::silu(norm(x));
}

// Cosmos channel (k2, k1, c) of the two-level patch ← haar_forward channel (c, m[k1], m[k2]),
// m swapping LH and HL: haar_forward orders a level's bands LL, horizontal detail, vertical
// detail, HH and its input-channel index is major; Cosmos orders LL, LH (vertical detail), HL,
// HH, band-major (torch.cat of the four bands).
const torch::Tensor& patch_order() {
  static const torch::Tensor order = [] {
    const std::int64_t m[4] = {0, 2, 1, 3};
    std::vector<std::int64_t> index;
    for (std::int64_t k2 = 0; k2 < 4; ++k2)
      for (std::int64_t k1 = 0; k1 < 4; ++k1)
        for (std::int64_t c = 0; c < kCosmosColours; ++c)
          index.push_back(c * 16 + m[k1] * 4 + m[k2]);
    return torch::tensor(index, torch::kLong);
  }();
  return order;
}

const torch::Tensor& unpatch_order() {
  static const torch::Tensor order = torch::argsort(patch_order());
  return order;
}

}  // namespace

// ---- options ------------------------------------------------------------------------------------

bool CosmosOptions::operator==(const CosmosOptions& other) const {
  return to_json() == other.to_json();
}

std::string CosmosOptions::to_json() const {
  nlohmann::json j;  // keys sorted: canonical
  j["channels"] = channels();
  j["channels_mult"] = channels_mult();
  j["num_res_blocks"] = num_res_blocks();
  j["z_channels"] = z_channels();
  j["latent_channels"] = latent_channels();
  j["patch_size"] = std::int64_t{1} << kCosmosPatchLevels;
  j["spatial_compression"] = kTokenizerStride;
  return j.dump();
}

CosmosOptions CosmosOptions::from_json(const std::string& json, const std::string& origin) {
  try {
    const nlohmann::json j = nlohmann::json::parse(json);
    if (j.at("patch_size").get<std::int64_t>() != (std::int64_t{1} << kCosmosPatchLevels) ||
        j.at("spatial_compression").get<std::int64_t>() != kTokenizerStride) {
      throw DataError(origin + ": Cosmos architecture " + json +
                      " is not a continuous image tokenizer at patch_size 4 and spatial "
                      "compression 16, the only one this port runs");
    }
    CosmosOptions o;
    o.channels(j.at("channels").get<std::int64_t>());
    o.channels_mult(j.at("channels_mult").get<std::vector<std::int64_t>>());
    o.num_res_blocks(j.at("num_res_blocks").get<std::int64_t>());
    o.z_channels(j.at("z_channels").get<std::int64_t>());
    o.latent_channels(j.at("latent_channels").get<std::int64_t>());
    return o;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(origin + ": invalid Cosmos architecture '" + json + "': " + e.what());
  }
}

// ---- patcher ------------------------------------------------------------------------------------

torch::Tensor cosmos_patch(const torch::Tensor& images) {
  if (images.dim() != 4 || images.size(1) != kCosmosColours) {
    throw DataError("Cosmos patcher: expected images [B,3,H,W], got " + c10::str(images.sizes()));
  }
  const torch::Tensor coefficients = haar_forward(images, kCosmosPatchLevels);
  return coefficients.index_select(1, patch_order().to(images.device())) * kCosmosPatchScale;
}

torch::Tensor cosmos_unpatch(const torch::Tensor& coefficients) {
  if (coefficients.dim() != 4 || coefficients.size(1) != kCosmosPatchChannels) {
    throw DataError("Cosmos unpatcher: expected coefficients [B,48,h,w], got " +
                    c10::str(coefficients.sizes()));
  }
  torch::Tensor haar =
      coefficients.index_select(1, unpatch_order().to(coefficients.device())) * kCosmosUnpatchScale;
  if (haar.scalar_type() == torch::kFloat64)
    return haar_inverse(haar.contiguous(), kCosmosPatchLevels);
  return haar_inverse_to_float(haar, kCosmosPatchLevels);
}

// ---- blocks -------------------------------------------------------------------------------------

CosmosResnetBlockImpl::CosmosResnetBlockImpl(const CosmosResnetBlockOptions& options_)
    : options(options_) {
  const std::int64_t in = options.in_channels(), out = options.out_channels();
  norm1 = register_module("norm1", cosmos_group_norm(in));
  conv1 = register_module("conv1", conv3x3(in, out));
  norm2 = register_module("norm2", cosmos_group_norm(out));
  conv2 = register_module("conv2", conv3x3(out, out));
  if (in != out) nin_shortcut = register_module("nin_shortcut", cosmos_conv1x1(in, out));
}

torch::Tensor CosmosResnetBlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = conv1(norm_silu(norm1, x));
  h = conv2(norm_silu(norm2, h));  // dropout 0 in the reference: no op
  return (nin_shortcut ? nin_shortcut(x) : x) + h;
}

CosmosAttnBlockImpl::CosmosAttnBlockImpl(std::int64_t channels) {
  norm = register_module("norm", cosmos_group_norm(channels));
  q = register_module("q", cosmos_conv1x1(channels, channels));
  k = register_module("k", cosmos_conv1x1(channels, channels));
  v = register_module("v", cosmos_conv1x1(channels, channels));
  proj_out = register_module("proj_out", cosmos_conv1x1(channels, channels));
}

torch::Tensor CosmosAttnBlockImpl::forward(const torch::Tensor& x) {
  const torch::Tensor h = norm(x);
  const std::int64_t b = x.size(0), c = x.size(1), height = x.size(2), width = x.size(3);
  // [B,C,N] → queries [B,N,C]; weights softmax(q·kᵀ/√C) over the keys [B,N,N].
  const torch::Tensor queries = q(h).reshape({b, c, height * width}).transpose(1, 2);
  const torch::Tensor keys = k(h).reshape({b, c, height * width});
  const torch::Tensor values = v(h).reshape({b, c, height * width});
  const torch::Tensor weights =
      torch::softmax(torch::bmm(queries, keys) * std::pow(static_cast<double>(c), -0.5), 2);
  const torch::Tensor attended =
      torch::bmm(values, weights.transpose(1, 2)).reshape({b, c, height, width});
  return x + proj_out(channels_last(attended));
}

CosmosDownsampleImpl::CosmosDownsampleImpl(std::int64_t channels) {
  conv = register_module(
      "conv",
      torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, channels, 3).stride(2).padding(0)));
}

torch::Tensor CosmosDownsampleImpl::forward(const torch::Tensor& x) {
  return conv(channels_last(torch::constant_pad_nd(x, {0, 1, 0, 1}, 0)));
}

CosmosUpsampleImpl::CosmosUpsampleImpl(std::int64_t channels) {
  conv = register_module("conv", conv3x3(channels, channels));
}

torch::Tensor CosmosUpsampleImpl::forward(const torch::Tensor& x) {
  // Nearest x2 (the reference's repeat_interleave on both axes: the same values).
  return conv(channels_last(torch::upsample_nearest2d(x, {2 * x.size(2), 2 * x.size(3)})));
}

CosmosLevelImpl::CosmosLevelImpl(std::int64_t in_channels, std::int64_t out_channels,
                                 std::int64_t blocks, bool with_downsample, bool with_upsample) {
  block = register_module("block", torch::nn::ModuleList());
  for (std::int64_t i = 0; i < blocks; ++i) {
    block->push_back(CosmosResnetBlock(
        CosmosResnetBlockOptions(i == 0 ? in_channels : out_channels, out_channels)));
  }
  if (with_downsample) downsample = register_module("downsample", CosmosDownsample(out_channels));
  if (with_upsample) upsample = register_module("upsample", CosmosUpsample(out_channels));
}

torch::Tensor CosmosLevelImpl::blocks(const torch::Tensor& x) {
  torch::Tensor h = x;
  for (const auto& b : *block)
    h = b->as<CosmosResnetBlockImpl>()->forward(h);
  return h;
}

torch::Tensor CosmosLevelImpl::resample(const torch::Tensor& x) {
  if (downsample) return downsample(x);
  if (upsample) return upsample(x);
  return x;
}

CosmosMidImpl::CosmosMidImpl(std::int64_t channels) {
  block_1 =
      register_module("block_1", CosmosResnetBlock(CosmosResnetBlockOptions(channels, channels)));
  attn_1 = register_module("attn_1", CosmosAttnBlock(channels));
  block_2 =
      register_module("block_2", CosmosResnetBlock(CosmosResnetBlockOptions(channels, channels)));
}

torch::Tensor CosmosMidImpl::forward(const torch::Tensor& x) {
  return block_2(attn_1(block_1(x)));
}

// ---- encoder and decoder ------------------------------------------------------------------------

CosmosEncoderImpl::CosmosEncoderImpl(const CosmosOptions& options_) : options(options_) {
  validate_cosmos(options);
  const auto& mult = options.channels_mult();
  const std::int64_t levels = static_cast<std::int64_t>(mult.size());
  conv_in = register_module("conv_in", conv3x3(kCosmosPatchChannels, options.channels()));
  down = register_module("down", torch::nn::ModuleList());
  std::int64_t width = options.channels();
  for (std::int64_t l = 0; l < levels; ++l) {
    const std::int64_t out = options.channels() * mult[l];
    down->push_back(
        CosmosLevel(width, out, options.num_res_blocks(), l < kCosmosResamplings, false));
    width = out;
  }
  mid = register_module("mid", CosmosMid(width));
  norm_out = register_module("norm_out", cosmos_group_norm(width));
  conv_out = register_module("conv_out", conv3x3(width, options.z_channels()));
}

std::vector<torch::Tensor> CosmosEncoderImpl::features(const torch::Tensor& coefficients,
                                                       std::int64_t count) {
  std::vector<torch::Tensor> out;
  torch::Tensor h = conv_in(channels_last(coefficients));
  for (std::int64_t l = 0; l < count; ++l) {
    auto* level = down[static_cast<std::size_t>(l)]->as<CosmosLevelImpl>();
    if (l > 0) h = down[static_cast<std::size_t>(l - 1)]->as<CosmosLevelImpl>()->resample(h);
    h = level->blocks(h);
    out.push_back(h);
  }
  return out;
}

torch::Tensor CosmosEncoderImpl::forward(const torch::Tensor& coefficients) {
  const std::int64_t levels = static_cast<std::int64_t>(down->size());
  torch::Tensor h = features(coefficients, levels).back();
  h = down[static_cast<std::size_t>(levels - 1)]->as<CosmosLevelImpl>()->resample(h);
  return conv_out(norm_silu(norm_out, mid(h)));
}

CosmosDecoderImpl::CosmosDecoderImpl(const CosmosOptions& options_) : options(options_) {
  validate_cosmos(options);
  const auto& mult = options.channels_mult();
  const std::int64_t levels = static_cast<std::int64_t>(mult.size());
  std::int64_t width = options.channels() * mult.back();
  conv_in = register_module("conv_in", conv3x3(options.z_channels(), width));
  mid = register_module("mid", CosmosMid(width));
  // Built deepest first (the order the widths flow in), stored finest first, as the reference.
  std::vector<CosmosLevel> levels_deep_first;
  for (std::int64_t l = levels - 1; l >= 0; --l) {
    const std::int64_t out = options.channels() * mult[l];
    levels_deep_first.push_back(CosmosLevel(width, out, options.num_res_blocks() + 1, false,
                                            l >= levels - kCosmosResamplings));
    width = out;
  }
  up = register_module("up", torch::nn::ModuleList());
  for (auto it = levels_deep_first.rbegin(); it != levels_deep_first.rend(); ++it)
    up->push_back(*it);
  norm_out = register_module("norm_out", cosmos_group_norm(width));
  conv_out = register_module("conv_out", conv3x3(width, kCosmosPatchChannels));
}

torch::Tensor CosmosDecoderImpl::forward(const torch::Tensor& z) {
  torch::Tensor h = mid(conv_in(channels_last(z)));
  for (std::int64_t l = static_cast<std::int64_t>(up->size()) - 1; l >= 0; --l) {
    auto* level = up[static_cast<std::size_t>(l)]->as<CosmosLevelImpl>();
    h = level->resample(level->blocks(h));
  }
  return conv_out(norm_silu(norm_out, h));
}

CosmosAutoencoderImpl::CosmosAutoencoderImpl(const CosmosOptions& options_) : options(options_) {
  // The reference's registration order, so named_parameters() lists its state dict's order.
  encoder = register_module("encoder", CosmosEncoder(options));
  decoder = register_module("decoder", CosmosDecoder(options));
  quant_conv = register_module("quant_conv",
                               cosmos_conv1x1(options.z_channels(), options.latent_channels()));
  post_quant_conv = register_module(
      "post_quant_conv", cosmos_conv1x1(options.latent_channels(), options.z_channels()));
}

torch::Tensor CosmosAutoencoderImpl::encode(const torch::Tensor& images) {
  return quant_conv(encoder(cosmos_patch(images))).contiguous();
}

torch::Tensor CosmosAutoencoderImpl::decode_coefficients(const torch::Tensor& latent) {
  return decoder(post_quant_conv(channels_last(latent)));
}

torch::Tensor CosmosAutoencoderImpl::decode(const torch::Tensor& latent) {
  return cosmos_unpatch(decode_coefficients(latent));
}

CosmosOutput CosmosAutoencoderImpl::forward(const torch::Tensor& images) {
  CosmosOutput out;
  out.latent = encode(images);
  out.reconstruction = decode(out.latent);
  return out;
}

}  // namespace wmfc

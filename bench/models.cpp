#include "bench/models.h"

#include <fstream>

#include "core/runtime.h"
#include "models/cosmos_tokenizer.h"
#include "models/native_tokenizer.h"
#include "pipeline/live.h"

namespace wmfc::bench {
namespace {

// Multiply-adds x 2 of a k x k convolution from `in` to `out` channels with an h x w output.
double conv_flop(std::int64_t in, std::int64_t out, std::int64_t k, std::int64_t h,
                 std::int64_t w) {
  return 2.0 * static_cast<double>(in * out * k * k) * static_cast<double>(h * w);
}

double resnet_flop(std::int64_t in, std::int64_t out, std::int64_t h, std::int64_t w) {
  return conv_flop(in, out, 3, h, w) + conv_flop(out, out, 3, h, w) +
         (in != out ? conv_flop(in, out, 1, h, w) : 0.0);
}

// The mid block: two ResnetBlocks and the attention (q, k, v, proj_out; q·kᵀ and v·weights).
double mid_flop(std::int64_t c, std::int64_t h, std::int64_t w) {
  const double n = static_cast<double>(h * w);
  return 2 * resnet_flop(c, c, h, w) + 4 * conv_flop(c, c, 1, h, w) + 2 * (2.0 * n * n * c);
}

// Resets the process's peak resident memory (VmHWM) to its current size; false where the kernel
// does not allow it (then the peak is the process's since its start).
bool reset_peak_resident() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  return static_cast<bool>(clear.flush());
}

constexpr std::int64_t kGemmSize = 2048;

// Best GFLOP/s of a 2048² matrix product in `dtype` (torch::mm: the BLAS library).
double gemm_gflops(torch::ScalarType dtype) {
  constexpr std::int64_t n = kGemmSize;
  const torch::Tensor a = torch::randn({n, n}).to(dtype), b = torch::randn({n, n}).to(dtype);
  const Timing t = time_calls(3, [&] { torch::mm(a, b); });
  return 2.0 * n * n * n / (t.best_ms * 1e6);
}

// Best GFLOP/s of the same product as a 1x1 convolution of 2048 channels over 2048 pixels in
// `dtype`: the convolution library (oneDNN) that runs the tokenizers' layers.
double conv_gemm_gflops(torch::ScalarType dtype) {
  constexpr std::int64_t n = kGemmSize;
  const torch::Tensor x = torch::randn({1, n, 32, n / 32}).to(dtype);
  const torch::Tensor w = torch::randn({n, n, 1, 1}).to(dtype);
  const Timing t = time_calls(3, [&] { torch::conv2d(x, w); });
  return 2.0 * n * n * n / (t.best_ms * 1e6);
}

}  // namespace

CosmosArithmetic cosmos_arithmetic(const CosmosOptions& o, std::int64_t height,
                                   std::int64_t width) {
  const auto& mult = o.channels_mult();
  const std::int64_t levels = static_cast<std::int64_t>(mult.size());
  std::int64_t h = height / 4, w = width / 4, c = o.channels();
  double encode = conv_flop(48, c, 3, h, w);
  for (std::int64_t l = 0; l < levels; ++l) {
    for (std::int64_t b = 0; b < o.num_res_blocks(); ++b) {
      encode += resnet_flop(c, o.channels() * mult[l], h, w);
      c = o.channels() * mult[l];
    }
    if (l < kCosmosResamplings) {
      h /= 2;
      w /= 2;
      encode += conv_flop(c, c, 3, h, w);
    }
  }
  encode += mid_flop(c, h, w) + conv_flop(c, o.z_channels(), 3, h, w) +
            conv_flop(o.z_channels(), o.latent_channels(), 1, h, w);
  double decode = conv_flop(o.latent_channels(), o.z_channels(), 1, h, w) +
                  conv_flop(o.z_channels(), c, 3, h, w) + mid_flop(c, h, w);
  for (std::int64_t l = levels - 1; l >= 0; --l) {
    for (std::int64_t b = 0; b <= o.num_res_blocks(); ++b) {
      decode += resnet_flop(c, o.channels() * mult[l], h, w);
      c = o.channels() * mult[l];
    }
    if (l >= levels - kCosmosResamplings) {
      h *= 2;
      w *= 2;
      decode += conv_flop(c, c, 3, h, w);
    }
  }
  decode += conv_flop(c, 48, 3, h, w);
  return {encode, decode};
}

std::shared_ptr<Tokenizer> untrained_tokenizer(const TokenizerOptions& options,
                                               std::int64_t* parameters, CosmosOptions* cosmos) {
  if (options.backend == "cosmos") {
    CosmosAutoencoder model = options.cosmos_weights.empty()
                                  ? CosmosAutoencoder(CosmosOptions())
                                  : load_cosmos_weights(options.cosmos_weights);
    if (cosmos != nullptr) *cosmos = model->options;
    if (parameters != nullptr) *parameters = parameter_count(*model);
    return std::make_shared<CosmosTokenizer>(model);
  }
  NativeAutoencoder autoencoder(options.native);
  if (parameters != nullptr) *parameters = parameter_count(*autoencoder);
  return std::make_shared<NativeTokenizer>(autoencoder);
}

ModelsBenchResult bench_models(const ModelsBenchOptions& options) {
  torch::manual_seed(0);
  ModelsBenchResult result;
  result.threads = threads_in_use();
  result.gemm_gflops = gemm_gflops(torch::kFloat32);
  result.gemm_bfloat16_gflops = gemm_gflops(torch::kBFloat16);
  result.conv_gemm_gflops = conv_gemm_gflops(torch::kFloat32);
  result.conv_gemm_bfloat16_gflops = conv_gemm_gflops(torch::kBFloat16);
  CosmosOptions cosmos;
  const bool is_cosmos = options.tokenizer.backend == "cosmos";
  const std::shared_ptr<Tokenizer> owned =
      untrained_tokenizer(options.tokenizer, &result.tokenizer_parameters, &cosmos);
  Tokenizer& tokenizer = *owned;
  result.tokenizer_description = tokenizer.description();
  WorldModel world_model(options.world_model);
  result.world_model_parameters = parameter_count(*world_model);
  const int repeats = options.repeats;

  for (const FrameSize& size : options.resolutions) {
    const torch::Tensor images = torch::rand({options.batch, 3, size.height, size.width}) * 2 - 1;
    torch::NoGradGuard no_grad;
    const torch::Tensor latents = tokenizer.encode(images);
    TokenizerTiming t;
    if (is_cosmos) {
      const CosmosArithmetic flop = cosmos_arithmetic(cosmos, size.height, size.width);
      t.encode_gflop = flop.encode / 1e9;
      t.decode_gflop = flop.decode / 1e9;
    }
    const bool peaks = reset_peak_resident();
    t.encode = time_calls(repeats, [&] { tokenizer.encode(images); });
    if (peaks) t.encode_peak_bytes = peak_resident_bytes();
    reset_peak_resident();
    t.decode = time_calls(repeats, [&] { tokenizer.decode(latents); });
    if (peaks) t.decode_peak_bytes = peak_resident_bytes();
    t.decode_bfloat16 = time_calls(
        repeats, [&] { tokenizer.decode_values(latents, InferencePrecision::kBFloat16); });
    result.tokenizer.push_back(t);
  }

  for (const FrameSize& size : options.resolutions) {
    WorldModelTiming t;
    t.latent = tokenizer.latent_shape(size.height, size.width);
    const LatentShape& shape = t.latent;
    std::vector<std::int64_t> sizes{options.batch, shape.channels, shape.height, shape.width};
    if (options.world_model.history() > 1)
      sizes.insert(sizes.begin() + 1, options.world_model.history());
    const torch::Tensor history = torch::randn(sizes);
    const torch::Tensor target =
        torch::randn({options.batch, shape.channels, shape.height, shape.width});
    world_model->train();
    t.forward_backward = time_calls(repeats, [&] {
      world_model->zero_grad();
      torch::mse_loss(world_model(history).next_latent, target).backward();
    });
    t.forward = time_calls(repeats, [&] {
      torch::NoGradGuard no_grad;
      world_model(history);
    });
    result.world_model.push_back(t);
  }
  return result;
}

}  // namespace wmfc::bench

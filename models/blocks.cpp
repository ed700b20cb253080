#include "models/blocks.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "core/artifacts.h"
#include "core/simd.h"

namespace wmfc {

namespace {

inline __attribute__((always_inline)) float bfloat16_to_float(std::uint16_t bits) {
  const std::uint32_t u = static_cast<std::uint32_t>(bits) << 16;
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

// Round to nearest even, as LibTorch converts; NaN stays a (quiet) NaN.
inline __attribute__((always_inline)) std::uint16_t float_to_bfloat16(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  const std::uint32_t rounded = (u + 0x7FFFu + ((u >> 16) & 1u)) >> 16;
  const bool nan = (u & 0x7FFFFFFFu) > 0x7F800000u;
  return static_cast<std::uint16_t>(nan ? 0x7FC0u : rounded);  // a select: the loop vectorises
}

// e^x for x in [-87, 88] (callers clamp): x = n·ln2 + r with |r| <= ln2/2, e^r by the Cephes
// polynomial (about 2 ulp in float, far below bfloat16's resolution), 2^n through the exponent
// bits.
inline __attribute__((always_inline)) float exp_reduced(float x) {
  constexpr float kLog2e = 1.44269504088896341f;
  constexpr float kLn2High = 0.693359375f;
  constexpr float kLn2Low = -2.12194440e-4f;
  constexpr float kRound = 12582912.0f;  // 1.5·2^23: adding it rounds to an integer
  const float n = (x * kLog2e + kRound) - kRound;
  const float r = x - n * kLn2High - n * kLn2Low;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const float er = p * r * r + r + 1.0f;
  const std::int32_t bits = (static_cast<std::int32_t>(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return er * scale;
}

// In blocks of kChunk values through a float buffer: three simple loops vectorise where one loop
// mixing 16- and 32-bit lanes does not.
WMFC_SIMD_CLONES void silu_bfloat16(
    const std::uint16_t* __restrict__ in, std::uint16_t* __restrict__ out, std::int64_t n) {
  constexpr std::int64_t kChunk = 1024;
  float x[kChunk];
  float y[kChunk];
  for (std::int64_t start = 0; start < n; start += kChunk) {
    const std::int64_t m = std::min(kChunk, n - start);
    for (std::int64_t i = 0; i < m; ++i)
      x[i] = bfloat16_to_float(in[start + i]);
    for (std::int64_t i = 0; i < m; ++i) {
      const float t = std::min(87.0f, std::max(-87.0f, -x[i]));
      y[i] = x[i] / (1.0f + exp_reduced(t));
    }
    for (std::int64_t i = 0; i < m; ++i)
      out[start + i] = float_to_bfloat16(y[i]);
  }
}

}  // namespace

torch::Tensor silu(const torch::Tensor& x) {
  if (x.scalar_type() != torch::kBFloat16 || !x.device().is_cpu() ||
      (torch::GradMode::is_enabled() && x.requires_grad()) || !x.is_non_overlapping_and_dense()) {
    return torch::silu(x);
  }
  // Dense in any memory order (channels-last included): one pass over the storage, and the
  // result keeps the input's strides.
  torch::Tensor y = torch::empty_like(x);
  const auto* in = reinterpret_cast<const std::uint16_t*>(x.data_ptr<at::BFloat16>());
  auto* out = reinterpret_cast<std::uint16_t*>(y.data_ptr<at::BFloat16>());
  at::parallel_for(0, x.numel(), 1 << 14, [&](std::int64_t begin, std::int64_t end) {
    silu_bfloat16(in + begin, out + begin, end - begin);
  });
  return y;
}

torch::Tensor channels_last(const torch::Tensor& x) {
  return x.dim() == 4 ? x.contiguous(at::MemoryFormat::ChannelsLast) : x;
}

torch::nn::Conv2d conv3x3(std::int64_t in, std::int64_t out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(1));
}

ResidualBlockImpl::ResidualBlockImpl(const ResidualBlockOptions& options_) : options(options_) {
  conv1 = register_module("conv1", conv3x3(options.channels(), options.channels()));
  conv2 = register_module("conv2", conv3x3(options.channels(), options.channels()));
  // A small residual branch at initialisation keeps deep stacks near the identity map, which lets
  // them train without normalisation layers.
  torch::NoGradGuard no_grad;
  conv2->weight.mul_(options.init_scale());
  conv2->bias.zero_();
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  return x + conv2(wmfc::silu(conv1(wmfc::silu(x))));
}

std::string module_content_hash(const std::string& header, const torch::nn::Module& module) {
  Hasher hasher;
  hasher.update(header);
  auto feed = [&](const std::string& name, const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    hasher.update(name);
    for (auto size : c.sizes())
      hasher.update(&size, sizeof(size));
    hasher.update(c.data_ptr(), static_cast<std::size_t>(c.numel()) * sizeof(float));
  };
  for (const auto& p : module.named_parameters())
    feed(p.key(), p.value());
  for (const auto& b : module.named_buffers())
    feed(b.key(), b.value());
  return hasher.hex();
}

}  // namespace wmfc

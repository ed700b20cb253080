// `wmfc bench models`: tokenizer encode/decode and world-model forward(+backward) time on random
// inputs, with untrained modules of the configured architectures (speed does not depend on the
// weights). tokenizer.backend cosmos times Cosmos-0.1-Tokenizer-CI16x16 (random weights, or the
// tokenizer.cosmos.weights file when set), with its arithmetic (GFLOP per frame), the peak resident
// memory of each measurement and a GEMM's GFLOP/s on the same cores for comparison.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bench/measure.h"
#include "models/cosmos_modules.h"
#include "models/tokenizer.h"
#include "models/tokenizer_factory.h"
#include "models/world_model.h"

namespace wmfc::bench {

struct ModelsBenchOptions {
  TokenizerOptions tokenizer;     // its native architecture is the one timed
  WorldModelOptions world_model;  // latent_channels: the tokenizer's
  std::vector<FrameSize> resolutions{{256, 144}, {512, 288}};  // frame sizes, each divisible by 16
  int batch = 32;                                              // frames (latents) per call
  int repeats = 5;                                             // timed calls per measurement
};

// Times per call of `batch` frames at one resolution, ms.
struct TokenizerTiming {
  Timing encode;
  Timing decode;
  Timing decode_bfloat16;  // decode_values at InferencePrecision::kBFloat16
  // Convolution and attention-matmul arithmetic per frame, GFLOP (cosmos only; 0 otherwise).
  double encode_gflop = 0;
  double decode_gflop = 0;
  // Peak resident memory of the process during each measurement (VmHWM, reset before it), bytes;
  // 0 when the kernel does not tell.
  std::int64_t encode_peak_bytes = 0;
  std::int64_t decode_peak_bytes = 0;
};

// Times per call of `batch` latents at one resolution, ms (train mode for forward+backward,
// an MSE loss against a random target; no gradient for forward).
struct WorldModelTiming {
  LatentShape latent;  // the latents of that resolution
  Timing forward_backward;
  Timing forward;
};

struct ModelsBenchResult {
  int threads = 0;                    // intra-op threads in use
  std::string tokenizer_description;  // Tokenizer::description()
  std::int64_t tokenizer_parameters = 0;
  // Best GFLOP/s of a 2048x2048 matrix product in float32 and bfloat16, on the same threads:
  // through the BLAS library (torch::mm) and as a 1x1 convolution (oneDNN, the tokenizers').
  double gemm_gflops = 0;
  double gemm_bfloat16_gflops = 0;
  double conv_gemm_gflops = 0;
  double conv_gemm_bfloat16_gflops = 0;
  std::int64_t world_model_parameters = 0;
  std::vector<TokenizerTiming> tokenizer;     // one per resolution, in the options' order
  std::vector<WorldModelTiming> world_model;  // one per resolution, in the options' order
};

// Multiply-adds x 2 of the Cosmos tokenizer's convolutions and attention matmuls for one frame of
// height x width (norms and activations, elementwise, are left out); the patcher is counted as
// nothing (the reference's runs as small grouped convolutions: 1.8 MFLOP at 256x144).
struct CosmosArithmetic {
  double encode = 0;
  double decode = 0;
};
CosmosArithmetic cosmos_arithmetic(const CosmosOptions& options, std::int64_t height,
                                   std::int64_t width);

// An untrained tokenizer of the configured backend and architecture, frozen exactly as a loaded
// one is (speed does not depend on the weights); cosmos: the tokenizer.cosmos.weights file where
// one is configured. `parameters`, when given, receives its parameter count; `cosmos` its
// architecture when the backend is cosmos.
std::shared_ptr<Tokenizer> untrained_tokenizer(const TokenizerOptions& options,
                                               std::int64_t* parameters = nullptr,
                                               CosmosOptions* cosmos = nullptr);

// Seeds torch with 0, builds the untrained tokenizer of the configured backend (frozen as a
// loaded one is) and world model, and times them at every resolution.
ModelsBenchResult bench_models(const ModelsBenchOptions& options);

}  // namespace wmfc::bench

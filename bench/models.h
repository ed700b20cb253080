// `wmfc bench models`: tokenizer encode/decode and world-model forward(+backward) time on random
// inputs, with untrained modules of the configured architectures (speed does not depend on the
// weights).
#pragma once

#include <cstdint>
#include <vector>

#include "bench/measure.h"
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
};

// Times per call of `batch` latents at one resolution, ms (train mode for forward+backward,
// an MSE loss against a random target; no gradient for forward).
struct WorldModelTiming {
  LatentShape latent;  // the latents of that resolution
  Timing forward_backward;
  Timing forward;
};

struct ModelsBenchResult {
  int threads = 0;  // intra-op threads in use
  std::int64_t tokenizer_parameters = 0;
  std::int64_t world_model_parameters = 0;
  std::vector<TokenizerTiming> tokenizer;     // one per resolution, in the options' order
  std::vector<WorldModelTiming> world_model;  // one per resolution, in the options' order
};

// Seeds torch with 0, builds the untrained native tokenizer (frozen as a loaded one is) and
// world model, and times them at every resolution.
ModelsBenchResult bench_models(const ModelsBenchOptions& options);

}  // namespace wmfc::bench

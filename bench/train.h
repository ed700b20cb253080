// `wmfc bench train`: one world-model training step (training/world_model_task.h) on synthetic
// latents and frames, split into its parts — world model forward, decode through the frozen
// tokenizer, the loss terms, backward, optimizer — so the next speed-up is visible.
#pragma once

#include <string>
#include <vector>

#include "bench/measure.h"
#include "losses/composite.h"
#include "models/tokenizer_factory.h"
#include "models/world_model.h"

namespace wmfc::bench {

struct TrainBenchOptions {
  WorldModelOptions world_model;  // latent_channels is set to the tokenizer's
  LossOptions loss;
  TokenizerOptions tokenizer;    // backend and architecture (bench/models.h untrained_tokenizer)
  double lr = 1e-3;  // AdamW, no gradient clipping
  double weight_decay = 1e-4;
  FrameSize resolution;  // divisible by 16
  int batch = 32;        // frame pairs per step
  int repeats = 5;       // timed steps (after one untimed)
};

// One part of the training step: the upper median of its wall time over the timed steps, ms.
struct TrainStepPart {
  std::string name;
  double median_ms = 0;
};

struct TrainBenchResult {
  int threads = 0;                    // intra-op threads in use
  std::string loss;                   // CompositeLoss::description()
  std::string tokenizer_description;  // Tokenizer::description()
  // "world model forward", "decode (frozen tokenizer)", "loss forward", "backward",
  // "optimizer step", in training order.
  std::vector<TrainStepPart> parts;
  double step_ms = 0;           // the sum of the parts' medians
  double pairs_per_second = 0;  // batch / step_ms
  // The loss forward measured alone (no gradient), upper medians in ms: the pixel terms (rec +
  // cross + centre + latent) and the perceptual term (every term minus those, at least 0).
  double pixel_terms_ms = 0;
  double perceptual_ms = 0;
  std::string perceptual_name;  // CompositeLoss::perceptual_name(): "off" when there is none
};

// Seeds torch with 0, builds untrained modules of the configured architectures and the AdamW
// optimizer, and times the steps on random latents and frames.
TrainBenchResult bench_train(const TrainBenchOptions& options);

}  // namespace wmfc::bench

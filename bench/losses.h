// `wmfc bench losses`: forward+backward time of the composite training loss (losses/composite.h)
// on synthetic frames, per part, without the decoder (the prediction is a leaf tensor).
#pragma once

#include <optional>
#include <string>

#include "bench/measure.h"
#include "losses/composite.h"
#include "models/tokenizer_factory.h"

namespace wmfc::bench {

struct LossesBenchOptions {
  LossOptions loss;
  TokenizerOptions tokenizer;  // its native architecture serves the tokenizer perceptual backend
  FrameSize resolution;        // divisible by 16
  int batch = 32;              // frame pairs per call
  int repeats = 5;             // timed calls per measurement
};

// Times per call of `batch` frame pairs, ms.
struct LossesBenchResult {
  int threads = 0;                   // intra-op threads in use
  std::string loss;                  // CompositeLoss::description()
  Timing pixel_terms;                // rec + cross + centre + latent, fwd+bwd (perceptual weight 0)
  std::string perceptual_name;       // CompositeLoss::perceptual_name(); "off" when off
  std::optional<Timing> perceptual;  // the perceptual term alone, fwd+bwd; none when off
  Timing composite;                  // every term, fwd+bwd
  Timing composite_per_sample;       // Reduction::kNone, no gradient (the training_loss score)
};

// Seeds torch with 0, builds an untrained native tokenizer and the configured loss, and times
// the loss on random frames in [-1,1] whose next frame is the current one shifted by 2 pixels.
LossesBenchResult bench_losses(const LossesBenchOptions& options);

}  // namespace wmfc::bench

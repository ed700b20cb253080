// `wmfc bench score`: PairScorer::score_video, the path of `wmfc calibrate` and `wmfc eval`, on
// one synthetic video with the configured metrics (by default all nine of scores.h): the pairs of
// the world model through the frozen decoder, the composite loss of training_loss, the latent and
// frame-statistics distances.
// Untrained modules of the configured architectures (speed does not depend on the weights), and
// statistics fitted on random samples, as scripts/bench_reference.py score does.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bench/measure.h"
#include "losses/composite.h"
#include "models/native_tokenizer.h"
#include "models/world_model.h"

namespace wmfc::bench {

struct ScoreBenchOptions {
  WorldModelOptions world_model;  // latent_channels is set to the tokenizer's
  LossOptions loss;               // training_loss; its perceptual term runs in float32
  NativeAutoencoderOptions tokenizer;
  std::vector<std::string> metrics;  // metric keys; empty: every metric of scores.h
  FrameSize resolution;              // divisible by 16
  int frames = 100;                  // frames of the video (T − 1 pairs), >= 2
  int batch = 32;                    // pairs per batch (cache.batch_size)
  std::int64_t latent_std_window = 8;
  std::int64_t pca_dims = 64;     // of the latent statistics
  int statistics_samples = 2000;  // random samples the latent and frame statistics are fitted on
  int repeats = 3;                // timed calls (after one untimed)
};

struct ScoreBenchResult {
  int threads = 0;                   // intra-op threads in use
  std::vector<std::string> metrics;  // the metrics scored
  std::int64_t pairs = 0;            // T − 1
  Timing video;                      // one score_video call, ms
  double pairs_per_second = 0;       // pairs / best time
  double median_pairs_per_second = 0;
};

// Seeds torch with 0, builds the untrained models and statistics, and times score_video.
ScoreBenchResult bench_score(const ScoreBenchOptions& options);

}  // namespace wmfc::bench

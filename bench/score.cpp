#include "bench/score.h"

#include <algorithm>
#include <memory>
#include <vector>

#include "calibration/frame_stats.h"
#include "calibration/scorer.h"
#include "core/errors.h"
#include "core/runtime.h"

namespace wmfc::bench {

ScoreBenchResult bench_score(const ScoreBenchOptions& options) {
  if (options.frames < 2) throw UsageError("bench score: --frames must be at least 2");
  const std::int64_t t = options.frames;
  torch::manual_seed(0);
  auto tokenizer = std::make_shared<NativeTokenizer>(NativeAutoencoder(options.tokenizer));
  WorldModel model(
      WorldModelOptions(options.world_model).latent_channels(options.tokenizer.latent_channels()));
  model->eval();

  ScoreBenchResult result;
  result.threads = threads_in_use();
  result.metrics = options.metrics;
  if (result.metrics.empty()) {
    for (Metric metric : default_metrics())
      result.metrics.emplace_back(metric_key(metric));
  }
  PairScorer scorer(model, tokenizer, CompositeLoss(options.loss, tokenizer), result.metrics,
                    options.latent_std_window, options.batch);

  const LatentShape shape =
      tokenizer->latent_shape(options.resolution.height, options.resolution.width);
  const torch::Tensor latents = torch::randn({t, shape.channels, shape.height, shape.width});
  const torch::Tensor frames = torch::randint(
      0, 256, {t, 3, options.resolution.height, options.resolution.width}, torch::kUInt8);
  const torch::Tensor features = torch::rand({t, kFrameStatsDims}, torch::kFloat64);
  // Fitted beforehand in wmfc (on the training split), so outside the timed call.
  const std::int64_t n = options.statistics_samples;
  LatentStatsOptions latent_stats;
  latent_stats.pca_dims = options.pca_dims;
  // knn_distance: a bank of every sample, as of 14 training videos (the paper scale's).
  if (scorer.needs_neighbours()) latent_stats.neighbours = std::min<std::int64_t>(10, n);
  std::vector<std::int64_t> video_rows(14, n / 14);
  video_rows.back() += n % 14;
  scorer.set_latent_statistics(LatentStatistics::fit(
      torch::randn({n, latents[0].numel()}, torch::kFloat64), latent_stats, video_rows));
  LatentStatsOptions frame_stats;
  frame_stats.pca_dims = 0;
  scorer.set_frame_statistics(
      LatentStatistics::fit(torch::randn({n, kFrameStatsDims}, torch::kFloat64), frame_stats));

  result.pairs = t - 1;
  result.video =
      time_calls(options.repeats, [&] { scorer.score_video(latents, frames, features); });
  result.pairs_per_second = 1e3 * static_cast<double>(result.pairs) / result.video.best_ms;
  result.median_pairs_per_second = 1e3 * static_cast<double>(result.pairs) / result.video.median_ms;
  return result;
}

}  // namespace wmfc::bench

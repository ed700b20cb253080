// bench/: upper medians and call counts of the timing helpers, parameter counts against the
// PyTorch reference (scripts/bench_reference.py params, docs/results.md), and every measurement
// run once on tiny inputs, its results checked for shape and consistency.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench/losses.h"
#include "bench/measure.h"
#include "bench/models.h"
#include "bench/monitor.h"
#include "bench/score.h"
#include "bench/train.h"
#include "calibration/scores.h"
#include "core/errors.h"

namespace wmfc::bench {
namespace {

TEST(BenchMeasure, UpperMedianIsTheMiddleOfTheSortedValues) {
  EXPECT_EQ(upper_median({5.0}), 5.0);
  EXPECT_EQ(upper_median({4.0, 1.0, 3.0}), 3.0);
  EXPECT_EQ(upper_median({3.0, 1.0, 2.0, 4.0}), 3.0);  // v[n/2], not the mean of the middle two
}

TEST(BenchMeasure, TimeCallsWarmsUpOnceThenTimesEveryRepeat) {
  int calls = 0;
  const Timing t = time_calls(4, [&] { ++calls; });
  EXPECT_EQ(calls, 5);
  EXPECT_GE(t.best_ms, 0.0);
  EXPECT_LE(t.best_ms, t.median_ms);
  EXPECT_GE(t.cpu_ms, 0.0);
}

TEST(BenchMeasure, ParameterCountCountsEveryScalar) {
  torch::nn::Linear linear(3, 2);  // 3·2 weights + 2 biases
  EXPECT_EQ(parameter_count(*linear), 8);
}

TEST(BenchModels, ParameterCountsMatchThePyTorchReference) {
  ModelsBenchOptions options;
  options.resolutions = {{32, 16}};
  options.batch = 1;
  options.repeats = 1;
  const ModelsBenchResult r = bench_models(options);
  EXPECT_EQ(r.tokenizer_parameters, 3353296);    // native widths [48,96,192], blocks [1,1,2]
  EXPECT_EQ(r.world_model_parameters, 1002896);  // WorldModelOptions defaults
  EXPECT_GT(r.threads, 0);
  ASSERT_EQ(r.tokenizer.size(), 1u);
  EXPECT_GT(r.tokenizer[0].encode.best_ms, 0.0);
  EXPECT_GT(r.tokenizer[0].decode_bfloat16.median_ms, 0.0);
  ASSERT_EQ(r.world_model.size(), 1u);
  EXPECT_EQ(r.world_model[0].latent.channels, 16);
  EXPECT_EQ(r.world_model[0].latent.height, 1);
  EXPECT_EQ(r.world_model[0].latent.width, 2);
  EXPECT_GT(r.world_model[0].forward_backward.best_ms, 0.0);

  // The flat residual world model of experiments/common.yaml.
  options.world_model = WorldModelOptions().width(48).bottleneck_width(0).residual(true);
  EXPECT_EQ(bench_models(options).world_model_parameters, 97024);
}

// The Cosmos tokenizer: its arithmetic against the reference's as PyTorch's profiler counts it
// (tests/models/data/cosmos_ci16x16_flops.txt, scripts/make_cosmos_fixtures.py), and a run of the
// reduced random-weight model from its weights file.
TEST(BenchModels, CosmosArithmeticIsTheReferencesAndItsRunReportsIt) {
  std::ifstream in(std::string(WMFC_SOURCE_DIR) + "/tests/models/data/cosmos_ci16x16_flops.txt");
  ASSERT_TRUE(in);
  std::map<std::string, double> reference;
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    std::string what;
    double flop = 0;
    if (line[0] != '#' && fields >> what >> flop) reference[what] = flop;
  }
  const CosmosArithmetic flop = cosmos_arithmetic(CosmosOptions(), 144, 256);
  EXPECT_EQ(flop.decode, reference.at("decode"));  // 57.2 GFLOP
  // The reference's patcher runs as grouped convolutions (1,778,688 FLOP); the port's is no
  // convolution.
  EXPECT_EQ(reference.at("encode") - flop.encode, 1778688.0);

  ModelsBenchOptions options;
  options.tokenizer.backend = "cosmos";
  options.tokenizer.cosmos_weights =
      std::string(WMFC_SOURCE_DIR) + "/tests/models/data/cosmos_reduced_weights.safetensors";
  options.resolutions = {{32, 16}};
  options.batch = 1;
  options.repeats = 1;
  const ModelsBenchResult r = bench_models(options);
  EXPECT_EQ(r.tokenizer_parameters, 993408);
  EXPECT_NE(r.tokenizer_description.find("cosmos tokenizer"), std::string::npos);
  EXPECT_GT(r.gemm_gflops, 0.0);
  EXPECT_GT(r.conv_gemm_bfloat16_gflops, 0.0);
  ASSERT_EQ(r.tokenizer.size(), 1u);
  const CosmosOptions reduced = CosmosOptions().channels(32).channels_mult({1, 1, 2});
  EXPECT_DOUBLE_EQ(r.tokenizer[0].encode_gflop, cosmos_arithmetic(reduced, 16, 32).encode / 1e9);
  EXPECT_GT(r.tokenizer[0].decode_gflop, r.tokenizer[0].encode_gflop);
  EXPECT_GT(r.tokenizer[0].encode_peak_bytes, 0);
}

// The options of a run on `batch` frame pairs of 32x32 with one timed call.
template <typename Options>
Options tiny_run(int batch) {
  Options options;
  options.resolution = {32, 32};
  options.batch = batch;
  options.repeats = 1;
  return options;
}

TEST(BenchLosses, TimesEveryPartOfTheDefaultLoss) {
  LossesBenchOptions options = tiny_run<LossesBenchOptions>(1);
  const LossesBenchResult r = bench_losses(options);
  EXPECT_FALSE(r.loss.empty());
  EXPECT_GT(r.pixel_terms.best_ms, 0.0);
  ASSERT_TRUE(r.perceptual.has_value());  // the default perceptual backend: the tokenizer
  EXPECT_EQ(r.perceptual_name.rfind("tokenizer", 0), 0u) << r.perceptual_name;
  EXPECT_GT(r.composite.best_ms, 0.0);
  EXPECT_GT(r.composite_per_sample.best_ms, 0.0);

  options.loss.perceptual_weight(0);
  const LossesBenchResult without = bench_losses(options);
  EXPECT_FALSE(without.perceptual.has_value());
  EXPECT_EQ(without.perceptual_name, "off");
}

TEST(BenchTrain, PartsAddUpToTheStep) {
  const TrainBenchResult r = bench_train(tiny_run<TrainBenchOptions>(2));
  const std::vector<std::string> order = {"world model forward", "decode (frozen tokenizer)",
                                          "loss forward", "backward", "optimizer step"};
  ASSERT_EQ(r.parts.size(), order.size());
  double sum = 0;
  for (std::size_t i = 0; i < order.size(); ++i) {
    EXPECT_EQ(r.parts[i].name, order[i]);
    EXPECT_GE(r.parts[i].median_ms, 0.0);
    sum += r.parts[i].median_ms;
  }
  EXPECT_DOUBLE_EQ(r.step_ms, sum);
  EXPECT_DOUBLE_EQ(r.pairs_per_second, 1000.0 * 2 / r.step_ms);
  EXPECT_GE(r.perceptual_ms, 0.0);
  EXPECT_EQ(r.perceptual_name.rfind("tokenizer", 0), 0u) << r.perceptual_name;
  EXPECT_NE(r.tokenizer_description.find("native tokenizer"), std::string::npos);

  // The cosmos backend: its decoder in the step, its encoder features in the perceptual term.
  TrainBenchOptions cosmos = tiny_run<TrainBenchOptions>(1);
  cosmos.tokenizer.backend = "cosmos";
  cosmos.tokenizer.cosmos_weights =
      std::string(WMFC_SOURCE_DIR) + "/tests/models/data/cosmos_reduced_weights.safetensors";
  const TrainBenchResult c = bench_train(cosmos);
  EXPECT_NE(c.tokenizer_description.find("cosmos tokenizer"), std::string::npos)
      << c.tokenizer_description;
  EXPECT_EQ(c.perceptual_name.rfind("tokenizer (cosmos", 0), 0u) << c.perceptual_name;
  EXPECT_GT(c.pairs_per_second, 0.0);
}

TEST(BenchScore, ScoresEveryPairWithEveryMetric) {
  ScoreBenchOptions options = tiny_run<ScoreBenchOptions>(2);
  options.frames = 5;
  options.pca_dims = 4;
  options.statistics_samples = 20;
  const ScoreBenchResult r = bench_score(options);
  EXPECT_EQ(r.pairs, 4);
  ASSERT_EQ(r.metrics.size(), default_metrics().size());
  for (std::size_t i = 0; i < r.metrics.size(); ++i)
    EXPECT_EQ(r.metrics[i], metric_key(default_metrics()[i]));
  EXPECT_GT(r.video.best_ms, 0.0);
  EXPECT_DOUBLE_EQ(r.pairs_per_second, 1000.0 * 4 / r.video.best_ms);
  EXPECT_LE(r.median_pairs_per_second, r.pairs_per_second);

  options.metrics = {"latent_pred_error"};
  EXPECT_EQ(bench_score(options).metrics, options.metrics);
  options.frames = 1;
  try {
    bench_score(options);
    FAIL() << "no error";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "bench score: --frames must be at least 2");
  }
}

TEST(BenchMonitor, SyntheticFramesAreSeededAndDiffer) {
  const std::vector<cv::Mat> a = synthetic_frames(3, 32, 16);
  const std::vector<cv::Mat> b = synthetic_frames(3, 32, 16);
  ASSERT_EQ(a.size(), 3u);
  for (std::size_t t = 0; t < a.size(); ++t) {
    EXPECT_EQ(a[t].type(), CV_8UC3);
    EXPECT_EQ(a[t].cols, 32);
    EXPECT_EQ(a[t].rows, 16);
    EXPECT_EQ(cv::norm(a[t], b[t], cv::NORM_INF), 0.0);
  }
  EXPECT_GT(cv::norm(a[0], a[1], cv::NORM_INF), 0.0);
  // Pixel (0,0) of frame 0 is the gradient's 0 plus noise in [0,16).
  const cv::Vec3b p = a[0].at<cv::Vec3b>(0, 0);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT(p[c], 16);
}

TEST(BenchMonitor, MonitorsEveryPairAndServesEveryRequest) {
  MonitorBenchOptions options;
  options.resolution = {32, 32};
  options.frames = 4;
  options.clients = 2;
  options.requests = 2;
  options.workers = 1;
  options.world_width = 8;
  options.world_depth = 1;
  const MonitorBenchResult r = bench_monitor(options);
  EXPECT_EQ(r.monitor.frames, 4);
  EXPECT_EQ(r.monitor.pairs, 3);  // the unreachable bands never decide early
  EXPECT_EQ(r.monitor.latency.count(), 3u);
  // Every frame read once, every pair timed by stage; the stages inside the latency add up to
  // no more than it (the clock reads between them are the rest).
  EXPECT_EQ(r.monitor.stages.read.count(), 4u);
  double stage_sum = 0;
  for (const auto& [name, stats] : r.monitor.stages.named()) {
    if (stats == &r.monitor.stages.read) continue;
    EXPECT_EQ(stats->count(), 3u) << name;
    EXPECT_GE(stats->percentile(0.0), 0.0) << name;
    stage_sum += stats->mean();
  }
  EXPECT_GT(r.monitor.stages.encode.mean(), 0.0);
  EXPECT_LE(stage_sum, r.monitor.latency.mean());
  EXPECT_EQ(r.serve_failures, 0);
  EXPECT_EQ(r.serve_latency.count(), 4u);  // 2 clients × 2 timed requests, warm-ups left out
  EXPECT_GT(r.serve_requests_per_second, 0.0);
  EXPECT_NE(r.video.find("wmfc-bench-monitor-"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::path(r.video).parent_path()));
}

}  // namespace
}  // namespace wmfc::bench

#include "calibration/options.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "calibration/scores.h"
#include "core/errors.h"
#include "core/runtime.h"
#include "tests/calibration/test_helpers.h"

using wmfc::Config;
using wmfc::testing::error_of;

namespace {

wmfc::CalibrationOptions parse(const std::string& yaml) {
  return wmfc::calibration_options_from(Config::parse(yaml, "t.yaml").root().child("calibration"));
}

}  // namespace

TEST(CalibrationOptions, Defaults) {
  const auto o = parse("seed: 1\n");
  EXPECT_EQ(o.quantiles, (std::vector<double>{0.90, 0.95, 1.00}));
  EXPECT_EQ(o.quantile_method, wmfc::QuantileMethod::kEmpirical);  // the paper's rule
  EXPECT_EQ(o.test, wmfc::ScoreTest::kOneSided);                   // the paper's test
  EXPECT_EQ(o.stats_split, wmfc::Split::kTrain);
  EXPECT_EQ(o.statistics.pca_dims, 64);
  EXPECT_EQ(o.statistics.solver, wmfc::PcaSolver::kAuto);
  EXPECT_EQ(o.latent_std_window, 8);
  EXPECT_EQ(o.band_window, 1);  // the pair's own score, as the paper
  EXPECT_EQ(o.band_statistic, wmfc::BandStatistic::kExtremes);  // the trajectory maximum
  EXPECT_EQ(o.reader_resolution, wmfc::ReaderResolution::kModel);
  EXPECT_EQ(o.latent_stats_tail, 0);  // every latent of each statistics video
  EXPECT_EQ(o.frame_stats_tail, 0);   // every frame of each statistics video
  EXPECT_FALSE(o.reader_rim);         // the reader's confidence as it is
  // Every metric but the class head's, which only a world model with a class head scores, and
  // the reader's two, which read every frame.
  ASSERT_EQ(o.metrics.size(), wmfc::all_metrics().size() - 3);
  EXPECT_EQ(std::count(o.metrics.begin(), o.metrics.end(), "class_head"), 0);
  EXPECT_EQ(std::count(o.metrics.begin(), o.metrics.end(), "reader"), 0);
  EXPECT_EQ(std::count(o.metrics.begin(), o.metrics.end(), "reader_directed"), 0);
  EXPECT_EQ(o.metrics.front(), "reconstruction_error");
  EXPECT_EQ(o.metrics[3], "mahalanobis");
  EXPECT_EQ(o.metrics[4], "pca_residual");  // SPE beside T²
  EXPECT_EQ(o.metrics.back(), "frame_stats");
  // Without PCA there is no residual: the default list leaves it out.
  const auto full = parse("calibration:\n  pca_dims: full\n");
  EXPECT_EQ(full.metrics.size(), wmfc::all_metrics().size() - 4);
  EXPECT_EQ(std::count(full.metrics.begin(), full.metrics.end(), "pca_residual"), 0);
  // auto: bfloat16 exactly where the CPU computes it natively.
  EXPECT_EQ(o.tokenizer_precision, wmfc::native_bfloat16_flag().empty()
                                       ? wmfc::InferencePrecision::kFloat32
                                       : wmfc::InferencePrecision::kBFloat16);
}

TEST(CalibrationOptions, ReadsEveryKey) {
  const auto o = parse(
      "calibration:\n  quantiles: [1.0, 0.9]\n  quantile_method: conformal\n  stats_split: calib\n"
      "  pca_dims: full\n  pca_solver: randomized\n  latent_std_window: 4\n  band_window: 20\n"
      "  metrics: [mahalanobis, latent_pred_error]\n");
  EXPECT_EQ(o.quantiles, (std::vector<double>{0.9, 1.0}));  // sorted
  EXPECT_EQ(o.quantile_method, wmfc::QuantileMethod::kConformal);
  EXPECT_EQ(o.stats_split, wmfc::Split::kCalib);
  EXPECT_EQ(o.statistics.pca_dims, 0);
  EXPECT_EQ(o.statistics.solver, wmfc::PcaSolver::kRandomized);
  EXPECT_EQ(o.latent_std_window, 4);
  EXPECT_EQ(o.band_window, 20);
  EXPECT_EQ(o.metrics, (std::vector<std::string>{"latent_pred_error", "mahalanobis"}));
  EXPECT_EQ(parse("calibration:\n  pca_dims: 16\n").statistics.pca_dims, 16);
  EXPECT_EQ(parse("calibration:\n  test: two_sided\n").test, wmfc::ScoreTest::kTwoSided);
  EXPECT_EQ(parse("calibration:\n  band_statistic: last\n").band_statistic,
            wmfc::BandStatistic::kLast);
  EXPECT_EQ(parse("calibration:\n").band_reference, wmfc::BandReference::kTrajectory);
  EXPECT_EQ(parse("calibration:\n  band_reference: pair\n").band_reference,
            wmfc::BandReference::kPair);
  EXPECT_EQ(parse("calibration:\n  reader_resolution: source\n").reader_resolution,
            wmfc::ReaderResolution::kSource);
  EXPECT_EQ(parse("calibration:\n  frame_stats_tail: 30\n").frame_stats_tail, 30);
  EXPECT_EQ(parse("calibration:\n  latent_stats_tail: 20\n").latent_stats_tail, 20);
  EXPECT_TRUE(parse("calibration:\n  reader_rim: true\n").reader_rim);
  EXPECT_EQ(parse("calibration:\n  tokenizer_precision: float32\n").tokenizer_precision,
            wmfc::InferencePrecision::kFloat32);
  EXPECT_EQ(parse("calibration:\n  tokenizer_precision: bfloat16\n").tokenizer_precision,
            wmfc::InferencePrecision::kBFloat16);
}

TEST(CalibrationOptions, ExactErrors) {
  EXPECT_EQ(error_of([] { parse("calibration:\n  reader_rim: rim\n"); }),
            "t.yaml:2: calibration.reader_rim: must be true or false, got 'rim'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  quantiles: [0.9, 1.2]\n"); }),
            "t.yaml:2: calibration.quantiles: each quantile must be in (0, 1], got 1.2");
  EXPECT_EQ(error_of([] { parse("calibration:\n  quantiles: [0.9, 0.9]\n"); }),
            "t.yaml:2: calibration.quantiles: quantiles must be distinct");
  EXPECT_EQ(error_of([] { parse("calibration:\n  pca_dims: lots\n"); }),
            "t.yaml:2: calibration.pca_dims: must be a positive integer or 'full', got 'lots'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  pca_dims: 0\n"); }),
            "t.yaml:2: calibration.pca_dims: must be a positive integer or 'full', got '0'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  quantile_method: split\n"); }),
            "t.yaml:2: calibration.quantile_method: must be one of empirical|conformal, got "
            "'split'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  metrics: [latent_pred_error, psnr]\n"); }),
            "t.yaml:2: calibration.metrics: unknown metric 'psnr', expected one of "
            "reconstruction_error|latent_pred_error|latent_std|mahalanobis|pca_residual|"
            "l2_to_mean|cosine_to_mean|training_loss|latent_pred_ratio|knn_distance|"
            "class_head|reader|reader_directed|frame_stats");
  EXPECT_EQ(error_of([] { parse("calibration:\n  metrics: [class_head, frame_stats]\n"); }),
            "t.yaml:2: calibration.metrics: class_head needs world models with a class head; set "
            "world_model.class_head: true (and train them with train.head_weight > 0) or drop "
            "class_head");
  EXPECT_EQ(error_of([] {
              parse("calibration:\n  pca_dims: full\n  metrics: [mahalanobis, pca_residual]\n");
            }),
            "t.yaml:3: calibration.metrics: pca_residual needs a PCA subspace, but pca_dims is "
            "'full' (no residual); set calibration.pca_dims or drop pca_residual");
  EXPECT_EQ(error_of([] { parse("calibration:\n  test: both\n"); }),
            "t.yaml:2: calibration.test: must be one of one_sided|two_sided, got 'both'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  tokenizer_precision: half\n"); }),
            "t.yaml:2: calibration.tokenizer_precision: must be one of auto|float32|bfloat16, got "
            "'half'");
  EXPECT_THROW(parse("calibration:\n  latent_std_window: 1\n"), wmfc::ConfigError);
  EXPECT_EQ(error_of([] { parse("calibration:\n  reader_resolution: full\n"); }),
            "t.yaml:2: calibration.reader_resolution: must be one of model|source, got 'full'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  band_statistic: mean\n"); }),
            "t.yaml:2: calibration.band_statistic: must be one of extremes|last, got 'mean'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  band_reference: time\n"); }),
            "t.yaml:2: calibration.band_reference: must be one of trajectory|pair, got 'time'");
  EXPECT_EQ(error_of([] { parse("calibration:\n  band_window: 0\n"); }),
            "t.yaml:2: calibration.band_window: must be in [1, 100000], got 0");
  EXPECT_EQ(error_of([] { parse("calibration:\n  frame_stats_tail: -1\n"); }),
            "t.yaml:2: calibration.frame_stats_tail: must be in [0, 100000], got -1");
  EXPECT_EQ(error_of([] { parse("calibration:\n  latent_stats_tail: -2\n"); }),
            "t.yaml:2: calibration.latent_stats_tail: must be in [0, 100000], got -2");
}

TEST(CalibrationOptions, WorldModelsWithAClassHeadScoreItByDefault) {
  const auto section = Config::parse("seed: 1\n", "t.yaml");
  const auto o = wmfc::calibration_options_from(section.root().child("calibration"), true);
  ASSERT_EQ(o.metrics.size(), wmfc::all_metrics().size() - 2);  // all but the reader's two
  // Table order: after the kNN distance, before the baseline.
  EXPECT_EQ(o.metrics[o.metrics.size() - 2], "class_head");
  const auto listed =
      Config::parse("calibration:\n  metrics: [frame_stats, class_head]\n", "t.yaml");
  EXPECT_EQ(wmfc::calibration_options_from(listed.root().child("calibration"), true).metrics,
            (std::vector<std::string>{"class_head", "frame_stats"}));
}

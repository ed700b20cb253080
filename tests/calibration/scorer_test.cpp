// PairScorer: each score against its definition (DESIGN §4), computed here from the models' own
// outputs; batching invariance; history padding; missing inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "calibration/scorer.h"
#include "calibration/scores.h"
#include "core/tensor.h"
#include "models/native_tokenizer.h"
#include "reading/reader.h"
#include "tests/calibration/test_helpers.h"
#include "tests/eval/live_frames.h"

namespace wmfc {
namespace {

using testing::error_of;

const std::vector<std::string> kModelMetrics = {
    "reconstruction_error", "latent_pred_error", "latent_std",     "mahalanobis",
    "pca_residual",         "l2_to_mean",        "cosine_to_mean", "training_loss",
    "latent_pred_ratio",    "knn_distance"};

struct Fixture {
  std::shared_ptr<Tokenizer> tokenizer;
  torch::Tensor frames;   // [T,3,32,64] uint8
  torch::Tensor latents;  // [T,4,2,4]
};

Fixture make_fixture(std::int64_t frames = 7) {
  torch::manual_seed(3);
  NativeAutoencoderOptions options;
  options.latent_channels(4).widths({8, 8, 8}).blocks({1, 1, 1});
  Fixture f;
  f.tokenizer = std::make_shared<NativeTokenizer>(NativeAutoencoder(options));
  f.frames = torch::randint(0, 256, {frames, 3, 32, 64}, torch::kUInt8);
  torch::NoGradGuard no_grad;
  f.latents = f.tokenizer->encode(bytes_to_unit(f.frames));
  return f;
}

WorldModel trained_looking_model(std::int64_t history = 1) {
  torch::manual_seed(5);
  WorldModel model(WorldModelOptions()
                       .latent_channels(4)
                       .width(8)
                       .depth(1)
                       .bottleneck_width(8)
                       .residual(true)
                       .history(history));
  // The last convolution starts at zero (ẑ = z_t); perturb it so f(z) matters.
  torch::NoGradGuard no_grad;
  model->conv_out->weight.normal_(0.0, 0.1);
  return model;
}

// The latent statistics of the fixture's latents, as two videos of the kNN bank (frames 0–2 and
// 3–6), k = 2.
LatentStatistics fixture_statistics(const Fixture& f) {
  LatentStatsOptions stats;
  stats.pca_dims = 4;
  stats.neighbours = 2;
  const std::int64_t first = 3;
  return LatentStatistics::fit(f.latents.flatten(1), stats, {first, f.latents.size(0) - first});
}

PairScorer make_scorer(const Fixture& f, WorldModel model, std::int64_t batch = 32,
                       std::vector<std::string> metrics = kModelMetrics,
                       InferencePrecision precision = InferencePrecision::kFloat32) {
  PairScorer scorer(model, f.tokenizer, CompositeLoss(LossOptions(), f.tokenizer), metrics,
                    /*latent_std_window=*/3, batch, precision);
  scorer.set_latent_statistics(fixture_statistics(f));
  return scorer;
}

TEST(PairScorer, BFloat16DecodeChangesOnlyTheDecodedScoresAndOnlySlightly) {
  const Fixture f = make_fixture();
  WorldModel model = trained_looking_model();
  const PairScores exact = make_scorer(f, model).score_video(f.latents, f.frames, {});
  const PairScores fast = make_scorer(f, model, 32, kModelMetrics, InferencePrecision::kBFloat16)
                              .score_video(f.latents, f.frames, {});
  for (const auto& key : kModelMetrics) {
    const bool decoded = key == "reconstruction_error" || key == "training_loss";
    ASSERT_EQ(exact.at(key).size(), fast.at(key).size()) << key;
    bool differs = false;
    for (std::size_t i = 0; i < exact.at(key).size(); ++i) {
      const double a = exact.at(key)[i];
      const double b = fast.at(key)[i];
      differs |= a != b;
      if (decoded) {
        EXPECT_NEAR(b, a, 1e-2 * std::abs(a)) << key << " pair " << i;
      } else {
        EXPECT_EQ(b, a) << key << " pair " << i;
      }
    }
    EXPECT_EQ(differs, decoded) << key;  // the decoded scores really went through bfloat16
  }
}

TEST(Scores, MeanSquaredErrorIsThePerSampleMeanInDouble) {
  torch::manual_seed(7);
  // 189 values per sample: not a multiple of the kernel's eight partial sums.
  const torch::Tensor a = torch::randn({5, 3, 7, 9});
  const torch::Tensor b = torch::randn({5, 3, 7, 9});
  const torch::Tensor reference =
      (a.to(torch::kFloat64) - b.to(torch::kFloat64)).square().reshape({5, -1}).mean(1);
  const torch::Tensor mse = mean_squared_error(a, b);
  ASSERT_EQ(mse.scalar_type(), torch::kFloat64);
  EXPECT_TRUE(torch::allclose(mse, reference, 1e-14, 0));
  EXPECT_TRUE(torch::allclose(mean_squared_error(a.transpose(2, 3), b.transpose(2, 3)), reference,
                              1e-14, 0));
  EXPECT_TRUE(
      torch::equal(mean_squared_error(a.to(torch::kFloat64), b.to(torch::kFloat64)), reference));
  EXPECT_EQ(error_of([&] { mean_squared_error(a, b.slice(3, 0, 8)); }),
            "mean_squared_error: expected two tensors [B,...] of equal shape, got [5, 3, 7, 9] "
            "and [5, 3, 7, 8]");
}

TEST(PairScorer, EveryScoreMatchesItsDefinition) {
  const Fixture f = make_fixture();
  WorldModel model = trained_looking_model();
  PairScorer scorer = make_scorer(f, model);
  const PairScores scores = scorer.score_video(f.latents, f.frames, {});
  const std::int64_t pairs = f.latents.size(0) - 1;
  for (const auto& key : kModelMetrics)
    ASSERT_EQ(static_cast<std::int64_t>(scores.at(key).size()), pairs) << key;

  torch::NoGradGuard no_grad;
  model->eval();
  const torch::Tensor z_t = f.latents.slice(0, 0, pairs);
  const torch::Tensor z_next = f.latents.slice(0, 1);
  const torch::Tensor predicted = model->forward(z_t).next_latent;
  const torch::Tensor decoded = f.tokenizer->decode(predicted);
  const torch::Tensor x_next = bytes_to_unit(f.frames.slice(0, 1));
  const LatentStatistics stats = fixture_statistics(f);
  CompositeLoss loss(LossOptions(), f.tokenizer);
  LossInputs inputs{decoded, x_next, bytes_to_unit(f.frames.slice(0, 0, pairs)), predicted, z_next};
  const torch::Tensor training = loss->forward(inputs, Reduction::kNone).total;
  const std::vector<double> stds = latent_std_scores(f.latents, 3);

  for (std::int64_t t = 0; t < pairs; ++t) {
    const auto i = static_cast<std::size_t>(t);
    const double latent = (predicted[t] - z_next[t]).square().mean().item<double>();
    const double pixels = (decoded[t] - x_next[t]).square().mean().item<double>();
    const torch::Tensor zn = z_next[t].flatten().to(torch::kFloat64);
    const torch::Tensor mu = stats.mean();
    EXPECT_NEAR(scores.at("latent_pred_error")[i], latent, 1e-6 * (1 + latent));
    const double persistence = (z_t[t] - z_next[t]).square().mean().item<double>();
    EXPECT_NEAR(scores.at("latent_pred_ratio")[i],
                std::log(latent + 1e-8) - std::log(persistence + 1e-8), 1e-6);
    EXPECT_NEAR(scores.at("reconstruction_error")[i], pixels, 1e-6 * (1 + pixels));
    EXPECT_NEAR(scores.at("l2_to_mean")[i], (zn - mu).norm().item<double>(), 1e-6);
    const double cosine = (zn * mu).sum().item<double>() / (zn.norm() * mu.norm()).item<double>();
    EXPECT_NEAR(scores.at("cosine_to_mean")[i], 1.0 - cosine, 1e-6);
    EXPECT_NEAR(scores.at("mahalanobis")[i], stats.mahalanobis(zn.unsqueeze(0)).item<double>(),
                1e-9);
    // SPE: the squared part of z_{t+1} − μ outside the PCA basis V.
    const torch::Tensor c = zn - mu;
    const torch::Tensor v = stats.basis();
    const double spe = (c - v.matmul(v.t().matmul(c))).square().sum().item<double>();
    EXPECT_NEAR(scores.at("pca_residual")[i], spe, 1e-9 * (1 + spe));
    EXPECT_NEAR(scores.at("training_loss")[i], training[t].item<double>(), 1e-5);
    EXPECT_DOUBLE_EQ(scores.at("knn_distance")[i],
                     stats.knn_distance(zn.unsqueeze(0)).item<double>());
    EXPECT_DOUBLE_EQ(scores.at("latent_std")[i], stds[i]);
  }
}

// A video of the bank scored with its own rows left out (calibrate does so for the statistics
// split's videos): the kNN distance of each pair is the bank's with that video left out, and the
// other scores do not change.
TEST(PairScorer, TheKnnDistanceLeavesTheScoredBankVideoOut) {
  const Fixture f = make_fixture();
  PairScorer scorer = make_scorer(f, trained_looking_model());
  const PairScores in_bank = scorer.score_video(f.latents, f.frames, {});
  const PairScores left_out = scorer.score_video(f.latents, f.frames, {}, /*bank_video=*/1);
  const torch::Tensor expected =
      fixture_statistics(f).knn_distance(f.latents.slice(0, 1).flatten(1), 1);
  for (std::int64_t t = 0; t + 1 < f.latents.size(0); ++t) {
    const auto i = static_cast<std::size_t>(t);
    EXPECT_DOUBLE_EQ(left_out.at("knn_distance")[i], expected[t].item<double>());
    EXPECT_GE(left_out.at("knn_distance")[i], in_bank.at("knn_distance")[i]);
    EXPECT_EQ(left_out.at("mahalanobis")[i], in_bank.at("mahalanobis")[i]);
  }
  // Latent statistics without a bank cannot score it.
  LatentStatsOptions no_bank;
  no_bank.pca_dims = 4;
  EXPECT_EQ(error_of([&] {
              scorer.set_latent_statistics(LatentStatistics::fit(f.latents.flatten(1), no_bank));
            }),
            "knn_distance needs latent statistics with a kNN bank, but these have none: calibrate "
            "again with knn_distance in calibration.metrics");
}

TEST(PairScorer, TheClassHeadScoreIsTheNegativeLogOfTheOwnClassProbability) {
  const Fixture f = make_fixture();
  torch::manual_seed(6);
  WorldModel model(WorldModelOptions()
                       .latent_channels(4)
                       .width(8)
                       .depth(1)
                       .bottleneck_width(0)
                       .residual(true)
                       .class_head(true));
  {
    torch::NoGradGuard no_grad;
    model->head->weight.normal_(0.0, 3.0);  // logits of either sign, some large
  }
  const PairScores scores =
      make_scorer(f, model, 4, {"class_head", "latent_pred_error"}).score_video(f.latents, {}, {});
  torch::NoGradGuard no_grad;
  const torch::Tensor p =
      torch::sigmoid(model(f.latents.slice(0, 0, -1)).class_logit.to(torch::kFloat64));
  ASSERT_EQ(scores.at("class_head").size(), 6u);
  for (std::int64_t t = 0; t < 6; ++t) {
    EXPECT_NEAR(scores.at("class_head")[static_cast<std::size_t>(t)],
                -std::log(p[t].item<double>()), 1e-6);
  }
  // −log σ(x) without overflow at either end.
  const torch::Tensor extreme = class_head_score(torch::tensor({-1000.0, 0.0, 1000.0}));
  EXPECT_DOUBLE_EQ(extreme[0].item<double>(), 1000.0);
  EXPECT_DOUBLE_EQ(extreme[1].item<double>(), std::log(2.0));
  EXPECT_LT(extreme[2].item<double>(), 1e-300);
  // A world model without a head cannot score it.
  EXPECT_EQ(error_of([&] { make_scorer(f, trained_looking_model(), 4, {"class_head"}); }),
            "class_head needs a world model with a class head (world_model.class_head: true), got "
            "world_model{latent_channels=4,width=8,depth=1,history=1,residual=1,"
            "bottleneck_width=8,bottleneck_depth=2}");
}

TEST(PairScorer, TheReaderScoreIsOneMinusTheReadersConfidenceOverTheWindow) {
  const std::vector<double> needles = {-1.0, 20.0, -1.0, 200.0};
  std::vector<torch::Tensor> rgb;
  for (double needle : needles) {
    const cv::Mat bgr = test::gauge_frame(needle);
    rgb.push_back(
        torch::from_blob(bgr.data, {96, 128, 3}, torch::kUInt8).flip(2).permute({2, 0, 1}).clone());
  }
  const torch::Tensor frames = torch::stack(rgb);  // [T,3,96,128] uint8 RGB, as videos load
  const torch::Tensor latents = torch::randn({4, 4, 2, 4});
  const Fixture f = make_fixture();
  PairScorer scorer(trained_looking_model(), f.tokenizer, CompositeLoss(LossOptions(), f.tokenizer),
                    {"reader"}, 3);
  EXPECT_TRUE(scorer.needs_frames());
  EXPECT_TRUE(scorer.needs_readings());
  // The oracle: the reader on each drawn BGR frame itself.
  std::vector<double> r;
  int read = 0;
  for (double needle : needles) {
    const reading::GaugeReading reading =
        reading::read_gauge(test::gauge_frame(needle), std::nullopt);
    r.push_back(1.0 - (reading.readable ? reading.confidence : 0.0));
    read += reading.readable ? 1 : 0;
  }
  EXPECT_EQ(read, 2);    // both gauges, not the walls
  EXPECT_EQ(r[0], 1.0);  // a wall: nothing to read
  EXPECT_LT(r[1], 0.7);  // a drawn gauge reads with confidence
  EXPECT_EQ(reader_scores(frames), r);
  // Pair t: the mean over frames max(0, t+2−w) … t+1, w = 3 (the latent_std window).
  const PairScores scores = scorer.score_video(latents, frames, {});
  ASSERT_EQ(scores.at("reader").size(), 3u);
  EXPECT_DOUBLE_EQ(scores.at("reader")[0], (r[0] + r[1]) / 2);
  EXPECT_DOUBLE_EQ(scores.at("reader")[1], (r[0] + r[1] + r[2]) / 3);
  EXPECT_DOUBLE_EQ(scores.at("reader")[2], (r[1] + r[2] + r[3]) / 3);
  // Readings the caller has already (eval reads each video once for both models) are used as
  // they are: readings of other frames give other scores, and a count that is not the frames'
  // is refused.
  EXPECT_EQ(scorer.score_video(latents, frames, {}, -1, r).at("reader"), scores.at("reader"));
  const std::vector<double> blank(4, 1.0);
  EXPECT_EQ(scorer.score_video(latents, frames, {}, -1, blank).at("reader"),
            (std::vector<double>{1.0, 1.0, 1.0}));
  EXPECT_EQ(error_of([&] {
              scorer.score_video(latents, frames, {}, -1, {0.5, 0.5});
            }),
            "scoring: 4 latents but 2 frame readings");
  EXPECT_EQ(error_of([] {
              reader_scores(torch::zeros({2, 1, 8, 8}, torch::kUInt8));
            }),
            "reader_scores: expected uint8 frames [B,3,H,W], got [2, 1, 8, 8] Byte");
  // The same reader on the BGR frames themselves (the source frames eval decodes).
  std::vector<cv::Mat> bgr;
  for (double needle : needles)
    bgr.push_back(test::gauge_frame(needle));
  EXPECT_EQ(reader_scores(bgr), r);
  // Weighed by the rim: 1 − confidence × the share of the dial's rim that shows. The drawn
  // gauges show theirs whole, so their scores stay; a dark band over the dial's right side
  // (across the rim, off the needle) lowers the last one's by the reader's own figures, and a
  // scorer set to it scores that.
  EXPECT_EQ(reader_scores(frames, true), r);
  std::vector<cv::Mat> patched;
  for (const cv::Mat& frame : bgr)
    patched.push_back(frame.clone());
  cv::rectangle(patched[3], cv::Rect(84, 30, 44, 36), cv::Scalar(20, 20, 22), cv::FILLED);
  const reading::GaugeReading covered = reading::read_gauge(patched[3], std::nullopt);
  ASSERT_TRUE(covered.readable) << reading::to_string(covered.refusal);
  ASSERT_LT(covered.rim_support.value(), 0.97);
  std::vector<double> rim_weighed = r;
  rim_weighed[3] = 1.0 - covered.confidence * covered.rim_support.value();
  EXPECT_EQ(reader_scores(patched, true), rim_weighed);
  EXPECT_DOUBLE_EQ(reader_scores(patched)[3], 1.0 - covered.confidence);
  std::vector<torch::Tensor> patched_rgb;
  for (const cv::Mat& frame : patched) {
    patched_rgb.push_back(torch::from_blob(frame.data, {96, 128, 3}, torch::kUInt8)
                              .flip(2)
                              .permute({2, 0, 1})
                              .clone());
  }
  PairScorer rim_scorer(trained_looking_model(), f.tokenizer,
                        CompositeLoss(LossOptions(), f.tokenizer), {"reader"}, 3);
  EXPECT_FALSE(rim_scorer.reader_rim());
  rim_scorer.set_reader_rim(true);
  EXPECT_DOUBLE_EQ(rim_scorer.score_video(latents, torch::stack(patched_rgb), {}).at("reader")[2],
                   (rim_weighed[1] + rim_weighed[2] + rim_weighed[3]) / 3);
  bgr.push_back(cv::Mat(96, 128, CV_8UC1, cv::Scalar(0)));
  EXPECT_EQ(error_of([&] { reader_scores(bgr); }),
            "reader_scores: frame 4 is not 8-bit BGR (OpenCV type 0)");
  PairBatch bare;
  bare.history = latents.slice(0, 0, 1);
  bare.next_latent = latents.slice(0, 1, 2);
  bare.next_frame = bytes_to_unit(frames.slice(0, 1, 2));
  EXPECT_EQ(error_of([&] { scorer.score_pairs(bare); }), "scorer: reader needs one value per pair");

  // reader_directed: the same for the success model; the mean confidence, 1 − reader, for the
  // failure model, whose band a readable gauge leaves.
  PairScorer directed(trained_looking_model(), f.tokenizer,
                      CompositeLoss(LossOptions(), f.tokenizer), {"reader", "reader_directed"}, 3);
  EXPECT_TRUE(directed.needs_readings());
  EXPECT_EQ(error_of([&] { directed.score_video(latents, frames, {}); }),
            "scorer: reader_directed needs the model's class");
  directed.set_model_class(VideoClass::kSuccess);
  EXPECT_EQ(directed.score_video(latents, frames, {}).at("reader_directed"), scores.at("reader"));
  directed.set_model_class(VideoClass::kFailure);
  const PairScores against_failure = directed.score_video(latents, frames, {});
  EXPECT_EQ(against_failure.at("reader"), scores.at("reader"));
  ASSERT_EQ(against_failure.at("reader_directed").size(), 3u);
  EXPECT_DOUBLE_EQ(against_failure.at("reader_directed")[0], 1.0 - (r[0] + r[1]) / 2);
  EXPECT_DOUBLE_EQ(against_failure.at("reader_directed")[2], 1.0 - (r[1] + r[2] + r[3]) / 3);
}

TEST(PairScorer, UntrainedResidualModelScoresTheChangeBetweenFrames) {
  // The residual model's last layer starts at zero, so ẑ_{t+1} = z_t exactly.
  const Fixture f = make_fixture();
  torch::manual_seed(1);
  WorldModel model(
      WorldModelOptions().latent_channels(4).width(8).depth(1).bottleneck_width(8).residual(true));
  const PairScores scores =
      make_scorer(f, model, 32, {"latent_pred_error"}).score_video(f.latents, {}, {});
  const PairScores ratio =
      make_scorer(f, model, 32, {"latent_pred_ratio"}).score_video(f.latents, {}, {});
  for (std::int64_t t = 0; t + 1 < f.latents.size(0); ++t) {
    const double change = (f.latents[t + 1] - f.latents[t]).square().mean().item<double>();
    EXPECT_NEAR(scores.at("latent_pred_error")[static_cast<std::size_t>(t)], change,
                1e-7 * (1 + change));
    // It predicts persistence, so it is exactly as good as the reference.
    EXPECT_EQ(ratio.at("latent_pred_ratio")[static_cast<std::size_t>(t)], 0.0);
  }
}

// The persistence-corrected error: 0 for a model that predicts persistence, unchanged when the
// latents are scaled (a frame with less detail scales both errors), and its sign says which of
// the two predicts better.
TEST(ReferenceCorrectedError, IsALogRatioThatIgnoresScale) {
  torch::manual_seed(2);
  const torch::Tensor target = torch::randn({3, 4, 2, 4});
  const torch::Tensor reference = target + 0.5 * torch::randn_like(target);
  const torch::Tensor predicted = target + 0.1 * torch::randn_like(target);
  const torch::Tensor r = reference_corrected_error(predicted, reference, target);
  ASSERT_EQ(r.sizes(), (std::vector<std::int64_t>{3}));
  EXPECT_EQ(r.scalar_type(), torch::kFloat64);
  for (std::int64_t b = 0; b < 3; ++b) {
    const auto mse = [&](const torch::Tensor& x) {
      return (x[b].to(torch::kFloat64) - target[b].to(torch::kFloat64))
          .square()
          .mean()
          .item<double>();
    };
    const double model = mse(predicted), persistence = mse(reference);
    EXPECT_NEAR(r[b].item<double>(),
                std::log(model + kReferenceEpsilon) - std::log(persistence + kReferenceEpsilon),
                1e-9);
    EXPECT_LT(r[b].item<double>(), 0.0);  // the model is the better predictor
  }
  // Both errors 100x smaller (about 1e-4 and 2.5e-3): the same up to what ε adds (1e-4).
  const torch::Tensor scaled =
      reference_corrected_error(0.1 * predicted, 0.1 * reference, 0.1 * target);
  EXPECT_TRUE(torch::allclose(scaled, r, 0, 1e-3)) << scaled - r;
  EXPECT_TRUE(torch::equal(reference_corrected_error(reference, reference, target),
                           torch::zeros({3}, torch::kFloat64)));
  EXPECT_EQ(
      error_of([&] { reference_corrected_error(predicted, reference.slice(0, 0, 2), target); }),
      "mean_squared_error: expected two tensors [B,...] of equal shape, got [2, 4, 2, 4] and "
      "[3, 4, 2, 4]");
}

TEST(PairScorer, BatchSizeDoesNotChangeTheScores) {
  const Fixture f = make_fixture(9);
  WorldModel model = trained_looking_model();
  const PairScores whole = make_scorer(f, model, 32).score_video(f.latents, f.frames, {});
  const PairScores small = make_scorer(f, model, 3).score_video(f.latents, f.frames, {});
  const PairScores single = make_scorer(f, model, 1).score_video(f.latents, f.frames, {});
  for (const auto& key : kModelMetrics) {
    for (std::size_t i = 0; i < whole.at(key).size(); ++i) {
      const double tolerance = 1e-5 * (1 + std::abs(whole.at(key)[i]));
      EXPECT_NEAR(small.at(key)[i], whole.at(key)[i], tolerance) << key << " pair " << i;
      EXPECT_NEAR(single.at(key)[i], whole.at(key)[i], tolerance) << key << " pair " << i;
    }
  }
}

TEST(PairScorer, HistoryBeforeTheFirstFrameRepeatsTheFirstLatent) {
  const Fixture f = make_fixture(5);
  PairScorer scorer = make_scorer(f, trained_looking_model(2), 32, {"latent_pred_error"});
  const torch::Tensor h0 = scorer.history_of(f.latents, 0);
  ASSERT_EQ(h0.sizes(), (std::vector<std::int64_t>{2, 4, 2, 4}));
  EXPECT_TRUE(torch::equal(h0[0], f.latents[0]));
  EXPECT_TRUE(torch::equal(h0[1], f.latents[0]));
  const torch::Tensor h3 = scorer.history_of(f.latents, 3);
  EXPECT_TRUE(torch::equal(h3[0], f.latents[2]));
  EXPECT_TRUE(torch::equal(h3[1], f.latents[3]));
  EXPECT_EQ(scorer.score_video(f.latents, {}, {}).at("latent_pred_error").size(), 4u);
}

TEST(PairScorer, MissingInputsAreClearErrors) {
  const Fixture f = make_fixture(4);
  WorldModel model = trained_looking_model();
  EXPECT_EQ(error_of([&] { make_scorer(f, model).score_video(f.latents.slice(0, 0, 1), {}, {}); }),
            "scoring needs latents [T,C,h,w] with T >= 2 frames, got [1, 4, 2, 4]");
  EXPECT_EQ(error_of([&] { make_scorer(f, model).score_video(f.latents, {}, {}); }),
            "scoring: 4 latents but 0 frames (stale latent cache?)");
  PairScorer bare(model, f.tokenizer, CompositeLoss(LossOptions(), f.tokenizer), {"l2_to_mean"}, 3);
  EXPECT_EQ(error_of([&] { bare.score_video(f.latents, {}, {}); }),
            "scorer: latent statistics were not set");
  EXPECT_EQ(error_of([&] {
              PairScorer(model, f.tokenizer, CompositeLoss(LossOptions(), f.tokenizer),
                         {"latent_error"}, 3);
            }),
            "scorer: unknown metric 'latent_error'");
  EXPECT_TRUE(make_scorer(f, model).needs_frames());
  EXPECT_FALSE(make_scorer(f, model, 32, {"latent_pred_error", "mahalanobis"}).needs_frames());
  // pca_residual with full-space statistics (32 latent dims, pca_dims: full) has nothing to score.
  PairScorer spe(model, f.tokenizer, CompositeLoss(LossOptions(), f.tokenizer), {"pca_residual"},
                 3);
  EXPECT_TRUE(spe.needs_latent_statistics());
  LatentStatsOptions full;
  full.pca_dims = 0;
  EXPECT_EQ(error_of([&] {
              spe.set_latent_statistics(LatentStatistics::fit(f.latents.flatten(1), full));
            }),
            "pca_residual needs a PCA subspace, but the latent statistics span all 32 dims; set "
            "calibration.pca_dims below 32 or drop pca_residual from calibration.metrics");
}

}  // namespace
}  // namespace wmfc

// InspectionEngine (eval/inspection_engine.h) against the offline path `wmfc eval` takes: a video
// pushed frame by frame reaches the decision PairScorer::score_video + DecisionFunction::decide
// reach on the same frames, at the same frame pair, with the same scores.
#include "eval/inspection_engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibration/frame_stats.h"
#include "core/errors.h"
#include "core/tensor.h"
#include "core/video.h"
#include "models/native_tokenizer.h"
#include "tests/eval/live_frames.h"

namespace {

using wmfc::Action;
using wmfc::DecisionFunction;
using wmfc::InspectionEngine;
using wmfc::InspectionOptions;
using wmfc::InspectionUpdate;
using wmfc::PairScorer;
using wmfc::PairTiming;
using wmfc::VideoClass;
using wmfc::VideoDecision;

constexpr int kWidth = 64;
constexpr int kHeight = 32;

std::shared_ptr<wmfc::Tokenizer> tiny_tokenizer() {
  torch::manual_seed(1);
  wmfc::NativeAutoencoderOptions o;
  o.latent_channels(4).widths({8, 8, 8}).blocks({1, 1, 1});
  return std::make_shared<wmfc::NativeTokenizer>(wmfc::NativeAutoencoder(o));
}

std::shared_ptr<PairScorer> scorer(const std::shared_ptr<wmfc::Tokenizer>& tokenizer, int seed,
                                   const std::vector<std::string>& metrics,
                                   std::int64_t history = 1) {
  torch::manual_seed(seed);
  wmfc::WorldModel model(
      wmfc::WorldModelOptions().latent_channels(4).width(8).depth(1).bottleneck_width(8).history(
          history));
  return std::make_shared<PairScorer>(model, tokenizer,
                                      wmfc::CompositeLoss(wmfc::LossOptions(), tokenizer), metrics,
                                      /*latent_std_window=*/3, /*batch_size=*/4);
}

std::vector<cv::Mat> video(int frames) {
  return wmfc::test::moving_bar_frames(frames);
}

// Nine calibration scores all equal to `eta`: at q = 0.9 the threshold is eta (k = 9 of n = 9).
wmfc::MetricBand band_at(const std::string& metric, double eta) {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 0; i < 9; ++i)
    scores.emplace_back("c" + std::to_string(i), eta);
  return wmfc::make_band(metric, scores, wmfc::QuantileMethod::kConformal);
}

struct Offline {
  std::vector<double> success, failure;  // per pair
};

// The offline path: the kept frames resized as read_video does, encoded in one batch, scored as
// one video.
Offline score_offline(const std::vector<cv::Mat>& frames, std::int64_t skip,
                      const std::shared_ptr<wmfc::Tokenizer>& tokenizer, const PairScorer& s,
                      const PairScorer& f, const std::string& metric) {
  torch::NoGradGuard no_grad;
  std::vector<cv::Mat> kept;
  for (std::size_t i = 0; i < frames.size(); i += static_cast<std::size_t>(skip))
    kept.push_back(wmfc::compress_frame(frames[i], kWidth, kHeight));
  const torch::Tensor bytes = wmfc::frames_to_bytes(kept);
  const torch::Tensor latents = tokenizer->encode(wmfc::bytes_to_unit(bytes));
  const torch::Tensor features = wmfc::frame_stats_features(kept);
  return {s.score_video(latents, bytes, features).at(metric),
          f.score_video(latents, bytes, features).at(metric)};
}

struct Live {
  std::vector<InspectionUpdate> updates;
  InspectionUpdate final;
};

Live run_live(const std::vector<cv::Mat>& frames, InspectionEngine& classifier) {
  Live live;
  for (const cv::Mat& frame : frames) {
    if (auto u = classifier.push(frame)) live.updates.push_back(*u);
  }
  live.final = classifier.finish();
  return live;
}

void expect_same_decision(const VideoDecision& live, const VideoDecision& offline) {
  EXPECT_EQ(live.pairs, offline.pairs);
  EXPECT_EQ(live.at_end, offline.at_end);
  EXPECT_EQ(live.at_detection, offline.at_detection);
  EXPECT_EQ(live.undecided, offline.undecided);
  EXPECT_EQ(live.detection.pair, offline.detection.pair);
  EXPECT_EQ(live.detection.frame, offline.detection.frame);
  for (const VideoClass c : wmfc::kModelClasses) {
    const wmfc::ClassDecision &l = live.classes[c], &o = offline.classes[c];
    EXPECT_EQ(l.firing.pair, o.firing.pair) << wmfc::to_string(c);
    EXPECT_NEAR(l.score, o.score, 1e-5 * (1 + o.score)) << wmfc::to_string(c);
    EXPECT_DOUBLE_EQ(l.p, o.p) << wmfc::to_string(c);
  }
}

struct Case {
  std::string metric;
  std::int64_t skip;
  std::int64_t history;
  std::int64_t window = 1;  // the bands' window (MetricBand::window)
  wmfc::BandStatistic statistic = wmfc::BandStatistic::kExtremes;  // MetricBand::statistic
  wmfc::BandReference reference = wmfc::BandReference::kTrajectory;  // MetricBand::reference
};

class LiveMatchesOffline : public ::testing::TestWithParam<Case> {};

TEST_P(LiveMatchesOffline, SameScoresDecisionAndDetectionFrame) {
  const Case c = GetParam();
  const auto tokenizer = tiny_tokenizer();
  const auto s = scorer(tokenizer, 2, {c.metric}, c.history);
  const auto f = scorer(tokenizer, 3, {c.metric}, c.history);
  const std::vector<cv::Mat> frames = video(13);
  const Offline raw = score_offline(frames, c.skip, tokenizer, *s, *f, c.metric);
  ASSERT_GE(raw.success.size(), 4u);
  wmfc::MetricBand windowed;  // the values the bands compare: the scores' trailing means
  windowed.window = c.window;
  const Offline offline{windowed.banded(raw.success), windowed.banded(raw.failure)};

  // Thresholds inside the banded range, so that each detector fires part-way (or not at all).
  std::vector<double> sorted_s = offline.success, sorted_f = offline.failure;
  std::sort(sorted_s.begin(), sorted_s.end());
  std::sort(sorted_f.begin(), sorted_f.end());
  // Midway between two scores: live and offline scores agree to ~1e-7, not bit for bit.
  const std::size_t m = sorted_s.size() / 2, n = sorted_f.size();
  wmfc::MetricBand band_s = band_at(c.metric, (sorted_s[m] + sorted_s[m + 1]) / 2);
  wmfc::MetricBand band_f = band_at(c.metric, (sorted_f[n - 2] + sorted_f[n - 1]) / 2);
  band_s.window = band_f.window = c.window;
  band_s.statistic = band_f.statistic = c.statistic;
  if (c.reference == wmfc::BandReference::kPair) {
    // Calibration trajectories that rise to their score over the video's pairs (their running
    // maximum, and their value, is the score at the last pair): a band lower early on.
    for (wmfc::MetricBand* band : {&band_s, &band_f}) {
      band->reference = wmfc::BandReference::kPair;
      const std::size_t pairs = raw.success.size();
      for (double score : band->scores) {
        std::vector<double> rising;
        for (std::size_t t = 0; t < pairs; ++t)
          rising.push_back(t + 1 == pairs ? score : score * 0.5 * (t + 1) / pairs);
        band->trajectories.push_back(rising);
      }
      band->index_pairs();
    }
  }
  const DecisionFunction function({band_s, band_f}, 0.9);
  const PairTiming timing{10.0, c.skip};
  const VideoDecision expected = function.decide({raw.success, raw.failure}, timing);
  // Pair by pair, whether a detector is outside its band (from the first firing on, under the
  // extremes statistic; while a run outside lasts, under `last`).
  wmfc::RunningDecision reference(function, timing);
  std::vector<bool> decided;
  for (std::size_t t = 0; t < raw.success.size(); ++t) {
    reference.push({raw.success[t], raw.failure[t]});
    decided.push_back(reference.decided());
  }
  ASSERT_EQ(reference.current().detection.pair, expected.detection.pair);
  ASSERT_TRUE(std::find(decided.begin(), decided.end(), true) != decided.end());

  InspectionEngine classifier(tokenizer, {s, f}, function,
                              InspectionOptions{kWidth, kHeight, timing});
  const Live live = run_live(frames, classifier);
  ASSERT_EQ(live.updates.size(), offline.success.size());
  for (std::size_t t = 0; t < live.updates.size(); ++t) {
    const InspectionUpdate& u = live.updates[t];
    EXPECT_EQ(u.pair, static_cast<std::int64_t>(t));
    EXPECT_EQ(u.frame, timing.frame_of_pair(u.pair));
    EXPECT_NEAR(u.scores[VideoClass::kSuccess], offline.success[t], 1e-5 * (1 + offline.success[t]))
        << t;
    EXPECT_NEAR(u.scores[VideoClass::kFailure], offline.failure[t], 1e-5 * (1 + offline.failure[t]))
        << t;
    // Pending while no detector is outside its band (under the extremes: until k̂).
    EXPECT_EQ(u.state == "pending", !decided[t]) << t;
    EXPECT_EQ(u.action.has_value(), decided[t]) << t;
  }
  expect_same_decision(live.final.decision, expected);
  EXPECT_EQ(live.final.state, wmfc::to_string(expected.at_end));
  // The live decision at k̂ is the class eval reads at detection (under `last` the class read at
  // k̂ is that of the runs that last to the end, which the state at k̂ may not have been).
  if (expected.detection.fired() && c.statistic == wmfc::BandStatistic::kExtremes) {
    const InspectionUpdate& at_detection =
        live.updates[static_cast<std::size_t>(expected.detection.pair)];
    EXPECT_EQ(at_detection.state, wmfc::to_string(expected.at_detection));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Metrics, LiveMatchesOffline,
    ::testing::Values(Case{"latent_pred_error", 1, 1}, Case{"latent_pred_error", 2, 1},
                      Case{"reconstruction_error", 1, 1}, Case{"latent_std", 1, 1},
                      Case{"latent_pred_error", 1, 2}, Case{"latent_pred_error", 1, 1, 3},
                      Case{"latent_pred_error", 1, 1, 3, wmfc::BandStatistic::kLast},
                      Case{"latent_pred_error", 1, 1, 3, wmfc::BandStatistic::kLast,
                           wmfc::BandReference::kPair}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return info.param.metric + "_skip" + std::to_string(info.param.skip) + "_history" +
             std::to_string(info.param.history) + "_window" + std::to_string(info.param.window) +
             "_" + wmfc::to_string(info.param.statistic) +
             (info.param.reference == wmfc::BandReference::kPair ? "_pair" : "");
    });

// Gauges and walls in turn, 128x96: the reader reads some frames and not others.
std::vector<cv::Mat> gauges_and_walls() {
  std::vector<cv::Mat> frames;
  for (int t = 0; t < 7; ++t)
    frames.push_back(wmfc::test::gauge_frame(t % 3 == 2 ? -1.0 : 40.0 * t));
  return frames;
}

// The reader scores both models' scorers give live, with the models' input width x height,
// equal `offline` pair by pair.
void expect_live_reader_scores(const std::shared_ptr<wmfc::Tokenizer>& tokenizer,
                               const std::shared_ptr<PairScorer>& s,
                               const std::shared_ptr<PairScorer>& f,
                               const std::vector<cv::Mat>& frames, int width, int height,
                               const std::vector<double>& offline) {
  const DecisionFunction function({band_at("reader", 0.5), band_at("reader", 0.5)}, 0.9);
  InspectionEngine classifier(tokenizer, {s, f}, function,
                              InspectionOptions{width, height, PairTiming{10.0, 1}});
  const Live live = run_live(frames, classifier);
  ASSERT_EQ(live.updates.size(), offline.size());
  for (std::size_t t = 0; t < offline.size(); ++t) {
    EXPECT_DOUBLE_EQ(live.updates[t].scores[VideoClass::kSuccess], offline[t]) << t;
    EXPECT_DOUBLE_EQ(live.updates[t].scores[VideoClass::kFailure], offline[t]) << t;
  }
}

TEST(LiveMatchesOfflineReader, TheReaderScoresOverTheSameWindowOfFrames) {
  const std::vector<cv::Mat> frames = gauges_and_walls();
  const auto tokenizer = tiny_tokenizer();
  const auto s = scorer(tokenizer, 2, {"reader"});
  const auto f = scorer(tokenizer, 3, {"reader"});
  torch::NoGradGuard no_grad;
  const torch::Tensor bytes = wmfc::frames_to_bytes(frames);
  const torch::Tensor latents = tokenizer->encode(wmfc::bytes_to_unit(bytes));
  const std::vector<double> offline = s->score_video(latents, bytes, {}).at("reader");
  ASSERT_EQ(offline.size(), 6u);
  EXPECT_GT(*std::max_element(offline.begin(), offline.end()),
            *std::min_element(offline.begin(), offline.end()));
  expect_live_reader_scores(tokenizer, s, f, frames, 128, 96, offline);
}

// calibration.reader_resolution: source: the live engine reads the camera's frame as it comes, not
// the models' resized copy, as eval reads the video decoded without the resize.
TEST(LiveMatchesOfflineReader, AtSourceResolutionTheReaderReadsTheCamerasFrames) {
  const std::vector<cv::Mat> frames = gauges_and_walls();  // the models' input 64x48
  std::vector<cv::Mat> resized;
  for (const cv::Mat& frame : frames)
    resized.push_back(wmfc::compress_frame(frame, 64, 48));
  const auto tokenizer = tiny_tokenizer();
  const auto s = scorer(tokenizer, 2, {"reader"});
  const auto f = scorer(tokenizer, 3, {"reader"});
  for (const auto& model : {s, f})
    model->set_reader_resolution(wmfc::ReaderResolution::kSource);
  EXPECT_FALSE(s->needs_frames());  // the resized frames are not read
  torch::NoGradGuard no_grad;
  const torch::Tensor latents =
      tokenizer->encode(wmfc::bytes_to_unit(wmfc::frames_to_bytes(resized)));
  const std::vector<double> source =
      s->score_video(latents, {}, {}, -1, wmfc::reader_scores(frames)).at("reader");
  const std::vector<double> model =
      wmfc::windowed_reader_scores(wmfc::reader_scores(resized), s->latent_std_window());
  ASSERT_EQ(source.size(), 6u);
  EXPECT_NE(source, model);  // the two resolutions read differently here
  expect_live_reader_scores(tokenizer, s, f, frames, 64, 48, source);
  // Without the source frames' readings the scorer cannot read them itself.
  try {
    s->score_video(latents, {}, {});
    ADD_FAILURE() << "scored without the source frames' readings";
  } catch (const wmfc::RuntimeError& e) {
    EXPECT_STREQ(e.what(),
                 "scoring: the reader reads the source frames (calibration.reader_resolution: "
                 "source), and only the frames at data.resolution were given: pass the source "
                 "frames' readings");
  }
}

// `n` calibration maxima evenly spread over [lo, hi]: a p-value that varies over that range.
wmfc::MetricBand band_over(const std::string& metric, double lo, double hi, int n = 39) {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 0; i < n; ++i)
    scores.emplace_back("c" + std::to_string(i), lo + (hi - lo) * i / (n - 1));
  return wmfc::make_band(metric, scores, wmfc::QuantileMethod::kConformal);
}

// A detector of two scores decides live as CombinedDecisionFunction::decide does offline: the
// same per-metric scores, p-values, firing pair and class.
TEST(LiveMatchesOfflineCombination, SameMetricScoresPValuesAndDetectionPair) {
  const auto tokenizer = tiny_tokenizer();
  const std::vector<std::string> metrics = {"latent_pred_error", "latent_std"};
  const auto s = scorer(tokenizer, 2, metrics);
  const auto f = scorer(tokenizer, 3, metrics);
  const std::vector<cv::Mat> frames = video(13);
  std::vector<Offline> offline;
  for (const std::string& metric : metrics)
    offline.push_back(score_offline(frames, 1, tokenizer, *s, *f, metric));
  // The success model's error climbs past every calibration maximum part-way through the video
  // (39 maxima spread from between its two smallest to between its third and second largest
  // values, live and offline scores agreeing to ~1e-7 only; Bonferroni's smallest p is 2/40 ≤
  // α = 4/40); the failure band and latent_std's sit above every score.
  std::vector<double> sorted = offline[0].success;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t n = sorted.size();
  ASSERT_GE(n, 4u);
  ASSERT_LT(sorted.back(), 1e6);
  std::vector<DecisionFunction> functions;
  functions.emplace_back(
      wmfc::PerClass<wmfc::MetricBand>{
          band_over(metrics[0], (sorted[0] + sorted[1]) / 2, (sorted[n - 3] + sorted[n - 2]) / 2),
          band_over(metrics[0], 1e6, 2e6)},
      0.9);
  functions.emplace_back(wmfc::PerClass<wmfc::MetricBand>{band_over(metrics[1], 1e6, 2e6),
                                                          band_over(metrics[1], 1e6, 2e6)},
                         0.9);
  const wmfc::CombinedDecisionFunction combination(
      wmfc::parse_combination("bonferroni(latent_pred_error+latent_std)"), functions);
  const PairTiming timing{10.0, 1};
  std::vector<wmfc::PerClass<std::vector<double>>> pair_scores;
  for (const Offline& o : offline)
    pair_scores.push_back({o.success, o.failure});
  const VideoDecision expected = combination.decide(pair_scores, timing);
  ASSERT_TRUE(expected.classes[VideoClass::kSuccess].firing.fired());
  ASSERT_FALSE(expected.classes[VideoClass::kFailure].firing.fired());
  ASSERT_GT(expected.detection.pair, 0);  // part-way: pending first, then decided

  InspectionEngine classifier(tokenizer, {s, f}, wmfc::Decider(combination),
                              InspectionOptions{kWidth, kHeight, timing});
  EXPECT_EQ(classifier.decider().key(), "bonferroni(latent_pred_error+latent_std)");
  const Live live = run_live(frames, classifier);
  ASSERT_EQ(live.updates.size(), offline[0].success.size());
  for (std::size_t t = 0; t < live.updates.size(); ++t) {
    const InspectionUpdate& u = live.updates[t];
    ASSERT_EQ(u.metric_scores.size(), 2u);
    for (std::size_t i = 0; i < metrics.size(); ++i) {
      EXPECT_EQ(u.metric_scores[i].first, metrics[i]);
      for (const VideoClass c : wmfc::kModelClasses) {
        const double want =
            c == VideoClass::kSuccess ? offline[i].success[t] : offline[i].failure[t];
        EXPECT_NEAR(u.metric_scores[i].second[c], want, 1e-5 * (1 + want)) << t;
      }
    }
    // The pair's score of a combination is its evidence so far, −ln p_c.
    for (const VideoClass c : wmfc::kModelClasses)
      EXPECT_DOUBLE_EQ(u.scores[c], -std::log(u.decision.classes[c].p)) << t;
    EXPECT_EQ(u.state == "pending", u.pair < expected.detection.pair) << t;
  }
  expect_same_decision(live.final.decision, expected);
  EXPECT_EQ(live.final.decision.metric, "bonferroni(latent_pred_error+latent_std)");
  EXPECT_EQ(live.final.state, "failure");  // the success detector alone fired
}

// Thresholds far below or above every score force each (D_s, D_f) outcome.
struct ActionCase {
  double eta_success, eta_failure;
  VideoClass decision;
  Action action;
  bool undecided;
};

class LiveActions : public ::testing::TestWithParam<ActionCase> {};

TEST_P(LiveActions, EachClassGivesItsAction) {
  const ActionCase c = GetParam();
  const auto tokenizer = tiny_tokenizer();
  const std::string metric = "latent_pred_error";
  const auto s = scorer(tokenizer, 2, {metric});
  const auto f = scorer(tokenizer, 3, {metric});
  const DecisionFunction function({band_at(metric, c.eta_success), band_at(metric, c.eta_failure)},
                                  0.9);
  InspectionEngine classifier(tokenizer, {s, f}, function,
                              InspectionOptions{kWidth, kHeight, PairTiming{10.0, 1}});
  const Live live = run_live(video(4), classifier);
  ASSERT_EQ(live.updates.size(), 3u);
  EXPECT_EQ(live.final.decision.at_end, c.decision);
  EXPECT_EQ(live.final.decision.undecided, c.undecided);
  EXPECT_EQ(live.final.state, wmfc::to_string(c.decision));
  ASSERT_TRUE(live.final.action.has_value());
  EXPECT_EQ(*live.final.action, c.action);
  if (c.undecided) {
    // Neither detector fired: pending on every pair, the (0,0) rule only at the end.
    for (const InspectionUpdate& u : live.updates) {
      EXPECT_EQ(u.state, "pending");
      EXPECT_FALSE(u.action.has_value());
    }
  } else {
    // Scores are > 0 = η on the first pair already.
    EXPECT_EQ(live.updates.front().state, wmfc::to_string(c.decision));
    EXPECT_EQ(live.updates.front().action, c.action);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Classes, LiveActions,
    ::testing::Values(ActionCase{1e9, 0.0, VideoClass::kSuccess, Action::kProceed, false},
                      ActionCase{0.0, 1e9, VideoClass::kFailure, Action::kRevisitLater, false},
                      ActionCase{0.0, 0.0, VideoClass::kOod, Action::kZoomAndRetry, false},
                      // (0,0): equal bands give equal p-values, and a tie goes to success.
                      ActionCase{1e9, 1e9, VideoClass::kSuccess, Action::kProceed, true}),
    [](const ::testing::TestParamInfo<ActionCase>& info) {
      return std::string(wmfc::to_string(info.param.decision)) +
             (info.param.undecided ? "_undecided" : "");
    });

// A gap (a stream reconnected): the pairs after restart_pairs() are those of a fresh stream, with
// skip counted from the first frame after the gap and the latent history of its frames only; the
// pair indices and the running maxima go on.
TEST(InspectionEngine, RestartPairsScoresTheFramesAfterTheGapAsAFreshStream) {
  const auto tokenizer = tiny_tokenizer();
  const auto s = scorer(tokenizer, 2, {"latent_pred_error"}, /*history=*/2);
  const auto f = scorer(tokenizer, 3, {"latent_pred_error"}, /*history=*/2);
  const DecisionFunction function(
      {band_at("latent_pred_error", 1e9), band_at("latent_pred_error", 1e9)}, 0.9);
  const std::vector<cv::Mat> frames = video(13);
  const std::vector<cv::Mat> after(frames.begin() + 6, frames.end());
  const Offline offline = score_offline(after, 2, tokenizer, *s, *f, "latent_pred_error");
  ASSERT_EQ(offline.success.size(), 3u);  // kept: after[0], [2], [4], [6]

  InspectionEngine classifier(tokenizer, {s, f}, function,
                              InspectionOptions{kWidth, kHeight, PairTiming{10.0, 2}});
  std::vector<InspectionUpdate> before;
  for (int i = 0; i < 5; ++i)  // kept 0, 2, 4: two pairs; frame 5 would be dropped by skip
    if (auto u = classifier.push(frames[static_cast<std::size_t>(i)])) before.push_back(*u);
  ASSERT_EQ(before.size(), 2u);
  classifier.restart_pairs();
  std::vector<InspectionUpdate> resumed;
  for (const cv::Mat& frame : after)
    if (auto u = classifier.push(frame)) resumed.push_back(*u);
  ASSERT_EQ(resumed.size(), 3u);
  double max_success =
      std::max(before[0].scores[VideoClass::kSuccess], before[1].scores[VideoClass::kSuccess]);
  for (std::size_t t = 0; t < resumed.size(); ++t) {
    const InspectionUpdate& u = resumed[t];
    EXPECT_EQ(u.pair, static_cast<std::int64_t>(t + 2));
    EXPECT_NEAR(u.scores[VideoClass::kSuccess], offline.success[t],
                1e-5 * (1 + offline.success[t]));
    EXPECT_NEAR(u.scores[VideoClass::kFailure], offline.failure[t],
                1e-5 * (1 + offline.failure[t]));
    max_success = std::max(max_success, u.scores[VideoClass::kSuccess]);
    EXPECT_DOUBLE_EQ(u.decision.classes[VideoClass::kSuccess].score, max_success);
  }
  EXPECT_EQ(classifier.finish().decision.pairs, 5);
}

TEST(InspectionEngine, RefusesBadFramesAndTooShortStreams) {
  const auto tokenizer = tiny_tokenizer();
  const auto s = scorer(tokenizer, 2, {"latent_pred_error"});
  const auto f = scorer(tokenizer, 3, {"latent_pred_error"});
  const DecisionFunction function(
      {band_at("latent_pred_error", 1.0), band_at("latent_pred_error", 1.0)}, 0.9);
  InspectionEngine classifier(tokenizer, {s, f}, function,
                              InspectionOptions{kWidth, kHeight, PairTiming{10.0, 1}});
  try {
    classifier.push(cv::Mat(32, 64, CV_8UC1));
    FAIL() << "a gray frame was accepted";
  } catch (const wmfc::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 0: expected an 8-bit 3-channel image"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(classifier.push(video(1).front()).has_value());
  try {
    classifier.finish();
    FAIL() << "one kept frame was decided";
  } catch (const wmfc::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("needs at least two kept frames"), std::string::npos)
        << e.what();
  }
}

}  // namespace

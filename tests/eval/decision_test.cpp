#include "eval/decision.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/errors.h"
#include "tests/calibration/test_helpers.h"
#include "tests/eval/model_classes.h"

using wmfc::Action;
using wmfc::combine_detectors;
using wmfc::DecisionFunction;
using wmfc::PairTiming;
using wmfc::QuantileMethod;
using wmfc::VideoClass;
using wmfc::testing::error_of;
using wmfc::testing::kF;
using wmfc::testing::kS;

namespace {

// Success band 1..9 and failure band 10..90 (n = 9): at q = 0.9, k = ceil(10 · 0.9) = 9, so
// η_s = 9 and η_f = 90.
wmfc::MetricBand band(double step, const std::string& metric = "latent_pred_error",
                      QuantileMethod method = QuantileMethod::kConformal) {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 1; i <= 9; ++i)
    scores.emplace_back("v" + std::to_string(i), step * i);
  return wmfc::make_band(metric, scores, method);
}

const DecisionFunction& decision() {
  static const DecisionFunction d({band(1.0), band(10.0)}, 0.9);
  return d;
}

const PairTiming kTiming{10.0, 2};  // 10 fps, skip 2: pair t is decided at frame 2(t+1)

}  // namespace

TEST(CombineDetectors, EveryBranch) {
  bool undecided = true;
  EXPECT_EQ(combine_detectors({false, true}, {0.1, 0.9}, &undecided), VideoClass::kSuccess);
  EXPECT_FALSE(undecided);
  EXPECT_EQ(combine_detectors({true, false}, {0.9, 0.1}, &undecided), VideoClass::kFailure);
  EXPECT_FALSE(undecided);
  EXPECT_EQ(combine_detectors({true, true}, {0.9, 0.9}, &undecided), VideoClass::kOod);
  EXPECT_FALSE(undecided);
  // (0,0): the larger conformal p-value decides, a tie goes to success.
  EXPECT_EQ(combine_detectors({false, false}, {0.6, 0.2}, &undecided), VideoClass::kSuccess);
  EXPECT_TRUE(undecided);
  EXPECT_EQ(combine_detectors({false, false}, {0.2, 0.6}, &undecided), VideoClass::kFailure);
  EXPECT_TRUE(undecided);
  EXPECT_EQ(combine_detectors({false, false}, {0.5, 0.5}, &undecided), VideoClass::kSuccess);
  EXPECT_TRUE(undecided);
}

// eval.undecided: a class named beforehand reads (0,0), and only (0,0); a video its band
// rejects is decided as before.
TEST(CombineDetectors, AClassNamedBeforehandReadsOnlyTheUndecided) {
  const auto failure = std::optional<VideoClass>(VideoClass::kFailure);
  bool undecided = false;
  EXPECT_EQ(combine_detectors({false, false}, {0.6, 0.2}, &undecided, failure),
            VideoClass::kFailure);
  EXPECT_TRUE(undecided);
  EXPECT_EQ(combine_detectors({false, true}, {0.6, 0.01}, &undecided, failure),
            VideoClass::kSuccess);
  EXPECT_FALSE(undecided);
  EXPECT_EQ(combine_detectors({true, false}, {0.01, 0.6}, &undecided, failure),
            VideoClass::kFailure);
  EXPECT_EQ(combine_detectors({true, true}, {0.01, 0.01}, &undecided, failure), VideoClass::kOod);
  EXPECT_EQ(combine_detectors({false, false}, {0.2, 0.6}, &undecided,
                              std::optional<VideoClass>(VideoClass::kSuccess)),
            VideoClass::kSuccess);
  EXPECT_EQ(wmfc::undecided_wording(std::nullopt), "labelled by the larger conformal p-value");
  EXPECT_EQ(wmfc::undecided_wording(failure), "read as failure (eval.undecided)");
}

TEST(Actions, MapClassesToTheLiveMonitorsActions) {
  EXPECT_EQ(wmfc::action_for(VideoClass::kSuccess), Action::kProceed);
  EXPECT_EQ(wmfc::action_for(VideoClass::kFailure), Action::kRevisitLater);
  EXPECT_EQ(wmfc::action_for(VideoClass::kOod), Action::kZoomAndRetry);
  EXPECT_STREQ(wmfc::to_string(Action::kProceed), "proceed");
  EXPECT_STREQ(wmfc::to_string(Action::kRevisitLater), "revisit_later");
  EXPECT_STREQ(wmfc::to_string(Action::kZoomAndRetry), "zoom_and_retry");
}

TEST(PairTiming, PairIsDecidedWhenItsSecondFrameArrives) {
  EXPECT_EQ(kTiming.frame_of_pair(0), 2);
  EXPECT_EQ(kTiming.frame_of_pair(4), 10);
  EXPECT_DOUBLE_EQ(kTiming.seconds_of_pair(4), 1.0);
}

TEST(DecisionFunction, ThresholdsFromTheBands) {
  EXPECT_EQ(decision().thresholds(kS).eta.eta, 9.0);
  EXPECT_EQ(decision().thresholds(kF).eta.eta, 90.0);
  EXPECT_EQ(decision().thresholds(kS).eta_conformal.eta, 9.0);  // the same rule
}

// The paper's rule: at q = 1 the detectors use the calibration maximum, while the conformal
// threshold beside it (the coverage table's) is +inf; at q = 0.85 the ranks are ceil(9 · 0.85) =
// 8 and ceil(10 · 0.85) = 9.
TEST(DecisionFunction, EmpiricalRuleWithTheConformalThresholdBeside) {
  const auto empirical = [](double step) {
    return band(step, "latent_pred_error", QuantileMethod::kEmpirical);
  };
  const DecisionFunction top({empirical(1.0), empirical(10.0)}, 1.0);
  EXPECT_EQ(top.thresholds(kS).eta.eta, 9.0);
  EXPECT_EQ(top.thresholds(kF).eta.eta, 90.0);
  EXPECT_TRUE(top.thresholds(kS).eta_conformal.infinite());
  EXPECT_EQ(top.thresholds(kF).eta_conformal.rank, 10);
  const auto d = top.decide({{1, 9.5}, {5, 50}}, kTiming);
  EXPECT_EQ(d.method, QuantileMethod::kEmpirical);
  EXPECT_EQ(d.classes[kS].firing.pair, 1);  // 9.5 > the maximum 9
  EXPECT_FALSE(d.classes[kF].firing.fired());
  EXPECT_EQ(d.at_end, VideoClass::kFailure);
  EXPECT_TRUE(d.classes[kS].eta_conformal.infinite());
  const DecisionFunction q85({empirical(1.0), empirical(10.0)}, 0.85);
  EXPECT_EQ(q85.thresholds(kS).eta.rank, 8);
  EXPECT_EQ(q85.thresholds(kS).eta.eta, 8.0);
  EXPECT_EQ(q85.thresholds(kS).eta_conformal.rank, 9);
  EXPECT_EQ(q85.thresholds(kF).eta_conformal.eta, 90.0);
}

// Failure detector fires first (pair 1), success detector later (pair 2): read at k̂ the video
// is a success, on the whole trajectory it is OOD.
TEST(DecisionFunction, ClassIsReadAtTheFirstDetection) {
  const auto d = decision().decide({{1, 5, 10, 3}, {20, 95, 0, 0}}, kTiming);
  EXPECT_EQ(d.pairs, 4);
  EXPECT_EQ(d.classes[kS].score, 10.0);
  EXPECT_EQ(d.classes[kF].score, 95.0);
  EXPECT_EQ(d.classes[kS].firing.pair, 2);
  EXPECT_EQ(d.classes[kS].firing.frame, 6);
  EXPECT_DOUBLE_EQ(d.classes[kS].firing.seconds, 0.6);
  EXPECT_EQ(d.classes[kF].firing.pair, 1);
  EXPECT_DOUBLE_EQ(d.classes[kF].firing.seconds, 0.4);
  EXPECT_EQ(d.detection.pair, 1);
  EXPECT_EQ(d.detection.frame, 4);
  EXPECT_DOUBLE_EQ(d.detection.seconds, 0.4);
  EXPECT_EQ(d.at_detection, VideoClass::kSuccess);
  EXPECT_EQ(d.at_end, VideoClass::kOod);
  EXPECT_EQ(d.decision(wmfc::ClassReadout::kAtEnd), VideoClass::kOod);
  EXPECT_FALSE(d.undecided);
  EXPECT_DOUBLE_EQ(d.classes[kS].p, 1.0 / 10.0);  // 10 exceeds every success calibration score
  EXPECT_DOUBLE_EQ(d.classes[kF].p, 1.0 / 10.0);
  EXPECT_EQ(d.classes[kS].n, 9);
  EXPECT_EQ(d.metric, "latent_pred_error");
  EXPECT_EQ(d.quantile, 0.9);
}

TEST(DecisionFunction, BothFiringOnOnePairIsOod) {
  const auto d = decision().decide({{1, 20, 0}, {5, 100, 0}}, kTiming);
  EXPECT_EQ(d.detection.pair, 1);
  EXPECT_EQ(d.at_detection, VideoClass::kOod);
  EXPECT_EQ(d.at_end, VideoClass::kOod);
}

TEST(DecisionFunction, KnownFailureAndSuccess) {
  const auto failure = decision().decide({{2, 9.5, 1}, {10, 20, 30}}, kTiming);  // 9.5 > 9
  EXPECT_EQ(failure.at_detection, VideoClass::kFailure);
  EXPECT_EQ(failure.at_end, VideoClass::kFailure);
  EXPECT_EQ(failure.detection.pair, 1);
  EXPECT_FALSE(failure.classes[kF].firing.fired());
  const auto success = decision().decide({{2, 3, 1}, {10, 91, 30}}, kTiming);
  EXPECT_EQ(success.at_detection, VideoClass::kSuccess);
  EXPECT_EQ(success.at_end, VideoClass::kSuccess);
}

// Scores equal to η do not fire (D = ℓ > η, strictly).
TEST(DecisionFunction, NeitherFiresThenPValuesDecide) {
  // ℓ_s = 9 → p_s = (1+1)/10; ℓ_f = 15 → p_f = (1+8)/10 → failure.
  const auto f = decision().decide({{9, 9, 9}, {15, 0, 0}}, kTiming);
  EXPECT_TRUE(f.undecided);
  EXPECT_FALSE(f.detection.fired());
  EXPECT_EQ(f.detection.frame, -1);
  EXPECT_TRUE(std::isnan(f.detection.seconds));
  EXPECT_DOUBLE_EQ(f.classes[kS].p, 0.2);
  EXPECT_DOUBLE_EQ(f.classes[kF].p, 0.9);
  EXPECT_EQ(f.at_detection, VideoClass::kFailure);
  EXPECT_EQ(f.at_end, VideoClass::kFailure);
  // ℓ_s = 5 → p_s = 6/10; ℓ_f = 50 → p_f = 6/10: a tie → success.
  const auto tie = decision().decide({{5}, {50}}, kTiming);
  EXPECT_TRUE(tie.undecided);
  EXPECT_DOUBLE_EQ(tie.classes[kS].p, tie.classes[kF].p);
  EXPECT_EQ(tie.at_detection, VideoClass::kSuccess);
}

TEST(DecisionFunction, InfiniteThresholdNeverFires) {
  const DecisionFunction d({band(1.0), band(10.0)}, 0.95);  // n = 9 < 19: both +inf
  EXPECT_TRUE(d.thresholds(kS).eta.infinite());
  const auto r = d.decide({{1e30}, {1e30}}, kTiming);
  EXPECT_FALSE(r.classes[kS].firing.fired());
  EXPECT_TRUE(r.undecided);
}

TEST(DecisionFunction, RejectsMismatchedInput) {
  EXPECT_EQ(error_of([] {
              decision().decide({{1, 2}, {1}}, kTiming);
            }),
            "latent_pred_error: the two models scored 2 and 1 frame pairs; expected the same, "
            "non-zero number");
  EXPECT_EQ(error_of([] {
              decision().decide({{}, {}}, kTiming);
            }),
            "latent_pred_error: the two models scored 0 and 0 frame pairs; expected the same, "
            "non-zero number");
  EXPECT_EQ(error_of([] {
              decision().decide({{1, NAN}, {1, 2}}, kTiming);
            }),
            "latent_pred_error: frame pair 1 has a NaN score (success nan, failure 2)");
  EXPECT_EQ(error_of([] {
              decision().decide({{1}, {1}}, PairTiming{0.0, 1});
            }),
            "latent_pred_error: frame timing needs fps > 0 and skip >= 1, got fps 0, skip 1");
  EXPECT_EQ(error_of([] {
              DecisionFunction({band(1.0), band(1.0, "mahalanobis")}, 0.9);
            }),
            "decision function: success band is for 'latent_pred_error', failure band for "
            "'mahalanobis'");
}

namespace {

// Two-sided bands of n = 9: maxima step·(1..9), minima step·(1..9)/10. At q = 0.8 each tail is
// at level 0.9: empirical k = ceil(8.1) = 9, so η = 9·step and η_lo = step/10.
wmfc::MetricBand two_sided(double step) {
  std::vector<std::pair<std::string, double>> maxima, minima;
  for (int i = 1; i <= 9; ++i) {
    maxima.emplace_back("v" + std::to_string(i), step * i);
    minima.emplace_back("v" + std::to_string(i), step * i / 10.0);
  }
  return wmfc::make_two_sided_band("reconstruction_error", maxima, minima,
                                   QuantileMethod::kEmpirical);
}

}  // namespace

// A score that falls below every calibration minimum fires the lower tail, on its running
// minimum, at the first pair that leaves the band; its p-value is the lower tail's, doubled.
TEST(DecisionFunction, TwoSidedFiresOnTheRunningMinimum) {
  const DecisionFunction f({two_sided(1.0), two_sided(10.0)}, 0.8);
  EXPECT_EQ(f.test(), wmfc::ScoreTest::kTwoSided);
  EXPECT_EQ(f.thresholds(kS).eta.eta, 9.0);
  EXPECT_DOUBLE_EQ(f.thresholds(kS).eta_low.eta, 0.1);
  EXPECT_DOUBLE_EQ(f.thresholds(kF).eta_low.eta, 1.0);
  // Success model: 0.5, 0.3, 0.05 → running min 0.05 < 0.1 at pair 2. Failure model: 2, 1.5, 3
  // stays inside [1, 90].
  const auto d = f.decide({{0.5, 0.3, 0.05, 4.0}, {2.0, 1.5, 3.0, 3.0}}, kTiming);
  EXPECT_EQ(d.test, wmfc::ScoreTest::kTwoSided);
  EXPECT_EQ(d.classes[kS].min, 0.05);
  EXPECT_EQ(d.classes[kS].score, 4.0);
  EXPECT_EQ(d.classes[kS].firing.pair, 2);
  EXPECT_FALSE(d.classes[kF].firing.fired());
  EXPECT_EQ(d.at_detection, VideoClass::kFailure);  // outside the success band only
  EXPECT_EQ(d.at_end, VideoClass::kFailure);
  // p_s: max 4 → p_hi = (1 + 6)/10; min 0.05 → p_lo = 1/10 → 2/10.
  EXPECT_DOUBLE_EQ(d.classes[kS].p, 0.2);
  // p_f: max 3 → p_hi = 1; min 1.5 → p_lo = (1 + 1)/10 → 0.4.
  EXPECT_DOUBLE_EQ(d.classes[kF].p, 0.4);
  // The same scores under one-sided bands fire nothing.
  const DecisionFunction one({band(1.0, "reconstruction_error", QuantileMethod::kEmpirical),
                              band(10.0, "reconstruction_error", QuantileMethod::kEmpirical)},
                             0.8);
  const auto o = one.decide({{0.5, 0.3, 0.05, 4.0}, {2.0, 1.5, 3.0, 3.0}}, kTiming);
  EXPECT_FALSE(o.classes[kS].firing.fired());
  EXPECT_TRUE(o.undecided);
  EXPECT_EQ(o.classes[kS].eta_low.eta, -std::numeric_limits<double>::infinity());
  // Bands of two tests do not make one decision function.
  EXPECT_EQ(error_of([] {
              DecisionFunction(
                  {two_sided(1.0), band(10.0, "reconstruction_error", QuantileMethod::kEmpirical)},
                  0.8);
            }),
            "decision function: the reconstruction_error bands use different tests (two_sided, "
            "one_sided)");
}

// A functional band compares the standardised score (s_t − μ_t)/σ_t with η, so a score that
// fits the profile's high first pairs (the approach) stays inside while the same raw value
// later, where the profile is low, leaves it.
TEST(DecisionFunction, FunctionalBandStandardisesEachPair) {
  wmfc::MetricBand s = band(1.0);  // standardised calibration maxima 1..9: η_s = 9 at q = 0.9
  wmfc::MetricBand f = band(10.0);
  s.profile.mean = {50.0, 50.0, 1.0};
  s.profile.sd = {10.0, 10.0, 1.0};
  s.profile.videos = 4;
  const DecisionFunction function({s, f}, 0.9);
  EXPECT_EQ(function.thresholds(kS).eta.eta, 9.0);
  // Raw success-model scores 120, 130, 11, 11: z = 7, 8, 10, 10 (the last pair past the profile's
  // end takes its last μ and σ) → fires at pair 2 on a raw score far below the first ones.
  const auto d = function.decide({{120.0, 130.0, 11.0, 11.0}, {1.0, 1.0, 1.0, 1.0}}, kTiming);
  EXPECT_EQ(d.classes[kS].score, 10.0);
  EXPECT_EQ(d.classes[kS].firing.pair, 2);
  EXPECT_EQ(d.at_detection, VideoClass::kFailure);
  // The same scores against the constant band fire at pair 0.
  const auto constant =
      decision().decide({{120.0, 130.0, 11.0, 11.0}, {1.0, 1.0, 1.0, 1.0}}, kTiming);
  EXPECT_EQ(constant.classes[kS].firing.pair, 0);
}

// With a band window w the thresholds apply to the trailing mean of the last w pairs: one pair
// far above η leaves a band of window 1 but not one of window 3, while a level above η that lasts
// w pairs leaves both; RunningDecision::banded gives that mean pair by pair.
TEST(DecisionFunction, BandWindowAveragesTheLastPairs) {
  wmfc::MetricBand s = band(1.0);  // η_s = 9 at q = 0.9
  const wmfc::MetricBand f = band(10.0);
  const std::vector<double> spike = {1.0, 1.0, 1.0, 20.0, 1.0, 1.0};
  const std::vector<double> lasting = {1.0, 1.0, 12.0, 12.0, 12.0, 1.0};
  const std::vector<double> calm(6, 1.0);
  EXPECT_EQ(DecisionFunction({s, f}, 0.9).decide({spike, calm}, kTiming).classes[kS].firing.pair,
            3);
  s.window = 3;
  const DecisionFunction windowed({s, f}, 0.9);
  const auto d = windowed.decide({spike, calm}, kTiming);
  EXPECT_FALSE(d.classes[kS].firing.fired());
  EXPECT_EQ(d.classes[kS].score, 22.0 / 3);  // (1 + 1 + 20)/3 at pairs 3..5
  EXPECT_EQ(windowed.decide({lasting, calm}, kTiming).classes[kS].firing.pair, 4);  // 36/3 > 9

  wmfc::RunningDecision running(windowed, kTiming);
  std::vector<double> seen;
  for (double v : lasting) {
    running.push({v, 1.0});
    seen.push_back(running.banded()[kS]);
  }
  EXPECT_EQ(seen, s.banded(lasting));
  EXPECT_EQ(seen, (std::vector<double>{1.0, 1.0, 14.0 / 3, 25.0 / 3, 12.0, 25.0 / 3}));
  EXPECT_EQ(running.current().classes[kS].score, 12.0);
}

// Under the band statistic `last` a detector compares the current pair's value, not the running
// maximum: it is outside its band while the value is, its firing is the first pair of the run
// outside that reaches the end (none when the video ends inside), and the class at the end is
// read from the last pair alone. The same video under the extremes stays fired. Bands of one
// metric must test the same statistic.
TEST(DecisionFunction, LastStatisticReadsTheStateTheVideoEndsIn) {
  wmfc::MetricBand s = band(1.0);                                      // η_s = 9 at q = 0.9
  wmfc::MetricBand f = band(10.0);                                     // η_f = 90
  const std::vector<double> recovers = {1.0, 12.0, 12.0, 2.0, 3.0};    // above η_s for two pairs
  const std::vector<double> failure = {95.0, 95.0, 95.0, 95.0, 50.0};  // back inside at the end
  const auto extremes = DecisionFunction({s, f}, 0.9).decide({recovers, failure}, kTiming);
  EXPECT_EQ(extremes.classes[kS].score, 12.0);
  EXPECT_EQ(extremes.classes[kS].firing.pair, 1);
  EXPECT_EQ(extremes.at_end, VideoClass::kOod);  // both have left their bands for good

  s.statistic = f.statistic = wmfc::BandStatistic::kLast;
  const DecisionFunction last({s, f}, 0.9);
  const auto d = last.decide({recovers, failure}, kTiming);
  EXPECT_EQ(d.classes[kS].score, 3.0);  // the last pair's value, both statistics
  EXPECT_EQ(d.classes[kS].min, 3.0);
  EXPECT_EQ(d.classes[kF].score, 50.0);
  EXPECT_DOUBLE_EQ(d.classes[kS].p, 8.0 / 10.0);  // (1 + #{3..9})/10
  EXPECT_DOUBLE_EQ(d.classes[kF].p, 6.0 / 10.0);  // (1 + #{50..90})/10
  EXPECT_FALSE(d.classes[kS].firing.fired());     // inside both bands at the end
  EXPECT_FALSE(d.classes[kF].firing.fired());
  EXPECT_TRUE(std::isnan(d.classes[kS].firing.seconds));
  EXPECT_FALSE(d.detection.fired());
  EXPECT_EQ(d.at_end, VideoClass::kSuccess);  // (0,0), the larger p-value
  EXPECT_EQ(d.at_detection, VideoClass::kSuccess);
  EXPECT_TRUE(d.undecided);
  {
    // Read as a failure when eval.undecided names it: the same video, the same bands and
    // p-values, still undecided; the running decision carries the rule.
    DecisionFunction cautious({s, f}, 0.9);
    cautious.set_undecided_as(VideoClass::kFailure);
    const auto c = cautious.decide({recovers, failure}, kTiming);
    EXPECT_EQ(c.at_end, VideoClass::kFailure);
    EXPECT_EQ(c.at_detection, VideoClass::kFailure);
    EXPECT_TRUE(c.undecided);
    EXPECT_EQ(c.classes[kS].p, d.classes[kS].p);
    EXPECT_EQ(c.undecided_as, std::optional<VideoClass>(VideoClass::kFailure));
  }

  // Pair by pair: the class of the current values, each detector's run outside, and k̂ with the
  // class read at it (the failure band alone at pair 0: success) until every run has ended.
  wmfc::RunningDecision running(last, kTiming);
  std::vector<VideoClass> at_end, at_detection;
  std::vector<std::int64_t> success_run, k_hat;
  for (std::size_t t = 0; t < recovers.size(); ++t) {
    running.push({recovers[t], failure[t]});
    at_end.push_back(running.current().at_end);
    at_detection.push_back(running.current().at_detection);
    success_run.push_back(running.current().classes[kS].firing.pair);
    k_hat.push_back(running.current().detection.pair);
  }
  const VideoClass kSucc = VideoClass::kSuccess, kOod = VideoClass::kOod;
  EXPECT_EQ(at_end, (std::vector<VideoClass>{kSucc, kOod, kOod, kSucc, kSucc}));
  EXPECT_EQ(at_detection, (std::vector<VideoClass>(5, kSucc)));
  EXPECT_EQ(success_run, (std::vector<std::int64_t>{-1, 1, 1, -1, -1}));
  EXPECT_EQ(k_hat, (std::vector<std::int64_t>{0, 0, 0, 0, -1}));

  // A video that ends outside: its firing is the start of the last run, not of the first.
  const auto again = last.decide({{12.0, 1.0, 12.0, 12.0}, {20.0, 20.0, 20.0, 20.0}}, kTiming);
  EXPECT_EQ(again.classes[kS].firing.pair, 2);
  EXPECT_EQ(again.detection.pair, 2);
  EXPECT_EQ(again.at_detection, VideoClass::kFailure);
  EXPECT_EQ(again.at_end, VideoClass::kFailure);

  // The class read at k̂ is that of the runs that last: both bands are left at pair 0 (OOD
  // there), the success band's run ends at pair 1, and k̂ = 0 stands with the failure band's
  // run alone: success.
  const auto ended = last.decide({{12.0, 1.0, 1.0}, {95.0, 95.0, 95.0}}, kTiming);
  EXPECT_EQ(ended.detection.pair, 0);
  EXPECT_FALSE(ended.classes[kS].firing.fired());
  EXPECT_EQ(ended.at_detection, VideoClass::kSuccess);
  // k̂ moves to the start of the run that lasts, and the class is read from it.
  const auto moved = last.decide({{12.0, 12.0, 1.0, 1.0}, {1.0, 95.0, 95.0, 95.0}}, kTiming);
  EXPECT_EQ(moved.detection.pair, 1);
  EXPECT_EQ(moved.at_detection, VideoClass::kSuccess);
  EXPECT_EQ(moved.at_end, VideoClass::kSuccess);

  // A band's trajectory statistic, as calibration takes it.
  EXPECT_EQ(s.trajectory({4.0, 12.0, 3.0}), (std::pair<double, double>{3.0, 3.0}));
  EXPECT_EQ(band(1.0).trajectory({4.0, 12.0, 3.0}), (std::pair<double, double>{12.0, 3.0}));
  EXPECT_EQ(error_of([&] { s.trajectory({}); }), "trajectory score of a video without frame pairs");

  f.statistic = wmfc::BandStatistic::kExtremes;
  EXPECT_EQ(error_of([&] {
              DecisionFunction({s, f}, 0.9);
            }),
            "decision function: the latent_pred_error bands test different statistics (last, "
            "extremes)");
}

// calibration.band_reference: pair. The success band's calibration videos stay low for their
// first two pairs (0.1·i, an approach every video shares) and end at i; a video at 5 there is
// outside the band of those pairs, though inside the whole trajectories' band (η = 9). It ends
// at 12, outside both: the same class, decided at the same last value, but its run outside
// starts at pair 0 against the pairs' band and at pair 2 against the trajectories'. The
// thresholds a decision carries are those of the pair it is at.
TEST(DecisionFunction, APerPairBandDatesTheFiringFromTheSamePairOfTheCalibrationVideos) {
  wmfc::MetricBand s = band(1.0);  // ends at 1 … 9: η_s = 9 at q = 0.9
  s.statistic = wmfc::BandStatistic::kLast;
  for (const std::string& id : s.videos) {
    const double i = std::stod(id.substr(1));
    s.trajectories.push_back({0.1 * i, 0.1 * i, i, i});
  }
  wmfc::MetricBand f = band(10.0);
  f.statistic = wmfc::BandStatistic::kLast;
  const PerClass<std::vector<double>> video{{5.0, 5.0, 12.0, 12.0}, {1.0, 1.0, 1.0, 1.0}};
  const auto whole = DecisionFunction({s, f}, 0.9).decide(video, kTiming);
  s.reference = f.reference = wmfc::BandReference::kPair;
  s.index_pairs();
  for (double score : f.scores)
    f.trajectories.push_back(std::vector<double>(4, score));  // the same band at every pair
  f.index_pairs();
  const DecisionFunction per_pair({s, f}, 0.9);
  const auto d = per_pair.decide(video, kTiming);
  EXPECT_EQ(whole.classes[kS].firing.pair, 2);
  EXPECT_EQ(d.classes[kS].firing.pair, 0);
  EXPECT_EQ(d.detection.pair, 0);
  EXPECT_EQ(whole.at_end, VideoClass::kFailure);
  EXPECT_EQ(d.at_end, VideoClass::kFailure);
  EXPECT_EQ(d.at_detection, VideoClass::kFailure);
  EXPECT_EQ(d.classes[kS].p, whole.classes[kS].p);  // the last pair: the trajectories' band
  EXPECT_DOUBLE_EQ(d.classes[kS].p, 0.1);
  EXPECT_EQ(d.classes[kS].eta.eta, 9.0);
  wmfc::RunningDecision running(per_pair, kTiming);
  running.push({5.0, 1.0});
  EXPECT_DOUBLE_EQ(running.current().classes[kS].eta.eta, 0.9);  // the band of pair 0
  EXPECT_DOUBLE_EQ(running.current().classes[kS].p, 0.1);
  EXPECT_EQ(running.current().at_end, VideoClass::kFailure);
}

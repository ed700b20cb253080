#include "eval/combination.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/config.h"
#include "core/errors.h"
#include "eval/options.h"
#include "eval/tables.h"
#include "tests/calibration/test_helpers.h"
#include "tests/eval/model_classes.h"

using wmfc::Combination;
using wmfc::CombinedDecisionFunction;
using wmfc::DecisionFunction;
using wmfc::MetricBand;
using wmfc::PairTiming;
using wmfc::PerClass;
using wmfc::PValueCombination;
using wmfc::QuantileMethod;
using wmfc::VideoClass;
using wmfc::testing::error_of;
using wmfc::testing::kF;
using wmfc::testing::kS;

namespace {

const PairTiming kPairsAt10Fps{10.0, 1};

// A band of n calibration maxima drawn from N(mean, 1), seeded.
MetricBand random_band(const std::string& metric, int n, double mean, QuantileMethod method,
                       unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(mean, 1.0);
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 0; i < n; ++i)
    scores.emplace_back("c" + std::to_string(i), normal(rng));
  return wmfc::make_band(metric, scores, method);
}

// Calibration maxima 1..9 (n = 9): p-value of a maximum s is (1 + #{i >= s})/10.
MetricBand step_band(const std::string& metric, double step = 1.0) {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 1; i <= 9; ++i)
    scores.emplace_back("v" + std::to_string(i), step * i);
  return wmfc::make_band(metric, scores, QuantileMethod::kConformal);
}

CombinedDecisionFunction combined(PValueCombination rule, std::vector<MetricBand> s,
                                  std::vector<MetricBand> f, double q) {
  Combination c{rule, {}};
  std::vector<DecisionFunction> functions;
  for (std::size_t i = 0; i < s.size(); ++i) {
    c.metrics.push_back(s[i].metric);
    functions.emplace_back(PerClass<MetricBand>{s[i], f[i]}, q);
  }
  return CombinedDecisionFunction(c, std::move(functions));
}

wmfc::EvalOptions eval_options(const std::string& yaml) {
  return wmfc::eval_options_from(wmfc::Config::parse(yaml, "t.yaml").root().child("eval"));
}

}  // namespace

TEST(Combination, KeysAndParsing) {
  const Combination c = wmfc::parse_combination("  cauchy( frame_stats + latent_pred_error ) ");
  EXPECT_EQ(c.rule, PValueCombination::kCauchy);
  EXPECT_EQ(c.metrics, (std::vector<std::string>{"frame_stats", "latent_pred_error"}));
  EXPECT_EQ(c.key(), "cauchy(frame_stats+latent_pred_error)");
  EXPECT_EQ(wmfc::parse_combination(c.key()).key(), c.key());
  EXPECT_TRUE(wmfc::is_combination_key(c.key()));
  EXPECT_FALSE(wmfc::is_combination_key("frame_stats"));
}

TEST(Combination, ParsingErrorsNameTheText) {
  const auto error = [](const std::string& text) {
    return error_of([&] { wmfc::parse_combination(text); });
  };
  EXPECT_EQ(error("frame_stats"),
            "combination 'frame_stats': expected rule(metric+metric+…), e.g. "
            "bonferroni(frame_stats+latent_pred_error)");
  EXPECT_EQ(error("fisher(frame_stats)"),
            "combination 'fisher(frame_stats)': unknown rule 'fisher' (expected bonferroni, cauchy "
            "or minp)");
  EXPECT_EQ(error("bonferroni(frame_stats + glare)"),
            "combination 'bonferroni(frame_stats + glare)': unknown metric 'glare'");
  EXPECT_EQ(error("bonferroni(frame_stats+frame_stats)"),
            "combination 'bonferroni(frame_stats+frame_stats)': 'frame_stats' appears twice");
  EXPECT_EQ(error("bonferroni(frame_stats+)"),
            "combination 'bonferroni(frame_stats+)': a metric is missing");
  EXPECT_THROW(wmfc::parse_combination("cauchy()"), wmfc::ConfigError);
}

// With one score the combination is the paper's detector under the bands' own rule: the same
// firings, k̂, classes and (0,0) cases on random trajectories, for both rules, two sizes and
// three levels (q = 1 included: the empirical rule takes the maximum, the conformal one never
// fires); under the Cauchy rule and under min-P, whose p-value of one one-sided score is that
// score's own.
TEST(Combination, OneScoreIsThePapersDetectorUnderTheBandsRule) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  int fired = 0;
  for (const QuantileMethod method : {QuantileMethod::kEmpirical, QuantileMethod::kConformal}) {
    for (const int n : {9, 45}) {
      for (const double q : {0.8, 0.9, 1.0}) {
        const MetricBand s = random_band("latent_pred_error", n, 2.0, method, 1);
        const MetricBand f = random_band("latent_pred_error", n + 3, 2.5, method, 2);
        const DecisionFunction paper({s, f}, q);
        for (const PValueCombination rule :
             {PValueCombination::kCauchy, PValueCombination::kMinP}) {
          const CombinedDecisionFunction one = combined(rule, {s}, {f}, q);
          for (int video = 0; video < 60; ++video) {
            // Trajectory maxima about 3 + N(0, 1), calibration maxima about 2 and 2.5.
            const double offset = 1.0 + noise(rng);
            PerClass<std::vector<double>> scores;
            for (auto [c, v] : scores) {
              for (int t = 0; t < 30; ++t)
                v.push_back(noise(rng) + offset);
            }
            const auto a = paper.decide(scores, kPairsAt10Fps);
            const auto b = one.decide({scores}, kPairsAt10Fps);
            for (const VideoClass c : {kS, kF}) {
              EXPECT_EQ(a.classes[c].firing.pair, b.classes[c].firing.pair) << n << " " << q;
              EXPECT_DOUBLE_EQ(a.classes[c].p, b.classes[c].p);
              fired += a.classes[c].firing.fired();
            }
            EXPECT_EQ(a.detection.pair, b.detection.pair);
            EXPECT_EQ(a.at_end, b.at_end);
            EXPECT_EQ(a.at_detection, b.at_detection);
            EXPECT_EQ(a.undecided, b.undecided);
            EXPECT_EQ(b.method, method);
            EXPECT_EQ(b.metric, std::string(wmfc::to_string(rule)) + "(latent_pred_error)");
          }
        }
      }
    }
  }
  EXPECT_GT(fired, 400);  // the comparison saw detectors fire, and not only on every video
  EXPECT_LT(fired, 2 * 2 * 2 * 3 * 60 * 2 * 2);
}

namespace {

// A one-sided band of the videos v1..v9 with maxima value(i).
template <typename Value>
MetricBand band_of_nine(const std::string& metric, Value value) {
  std::vector<std::pair<std::string, double>> scores;
  for (int i = 1; i <= 9; ++i)
    scores.emplace_back("v" + std::to_string(i), value(i));
  return wmfc::make_band(metric, scores, QuantileMethod::kConformal);
}

}  // namespace

// Min-P by hand. Nine calibration videos v_i with latent_pred_error maxima i and frame_stats
// maxima 10 − i (the scores disagree), conformal rule at q = 0.9: k = 9, α = 1/10. A video whose
// maxima reach 9.5 on both is beyond every calibration video on both: among the ten
// trajectories its p-values are 1/10 and 1/10, so T = 1/10, while v_i's are (11 − i)/10 and
// (i + 1)/10, T ≥ 2/10. Only it has T ≤ 1/10: p_s = 1/10 ≤ α, and the success detector fires.
// Bonferroni gives 2 · 1/10 = 0.2 > α: it cannot fire with nine videos; min-P can.
TEST(Combination, MinPByHand) {
  const auto up = [](int i) { return static_cast<double>(i); };
  const auto down = [](int i) { return 10.0 - i; };
  const auto far = [](int) { return 1000.0; };
  const std::vector<MetricBand> s = {band_of_nine("latent_pred_error", up),
                                     band_of_nine("frame_stats", down)};
  const std::vector<MetricBand> f = {band_of_nine("latent_pred_error", far),
                                     band_of_nine("frame_stats", far)};
  const auto minp = combined(PValueCombination::kMinP, s, f, 0.9);
  const auto bonferroni = combined(PValueCombination::kBonferroni, s, f, 0.9);
  // Pair 0 at 5 and 5: T = 6/10 for the video, and every calibration T is at most 6/10 → p = 1.
  const std::vector<PerClass<std::vector<double>>> scores = {
      PerClass<std::vector<double>>{{5.0, 9.5}, {5.0, 9.5}},
      PerClass<std::vector<double>>{{5.0, 9.5}, {5.0, 9.5}}};
  EXPECT_DOUBLE_EQ(minp.decide({PerClass<std::vector<double>>{{5.0}, {5.0}},
                                PerClass<std::vector<double>>{{5.0}, {5.0}}},
                               kPairsAt10Fps)
                       .classes[kS]
                       .p,
                   1.0);
  const auto v = minp.decide(scores, kPairsAt10Fps);
  EXPECT_EQ(v.metric, "minp(latent_pred_error+frame_stats)");
  EXPECT_DOUBLE_EQ(v.classes[kS].p, 0.1);
  EXPECT_EQ(v.classes[kS].firing.pair, 1);
  EXPECT_DOUBLE_EQ(v.classes[kF].p, 1.0);  // far below the failure bands
  EXPECT_FALSE(v.classes[kF].firing.fired());
  EXPECT_EQ(v.at_end, VideoClass::kFailure);
  EXPECT_TRUE(minp.silent_detector_notes().empty());
  const auto b = bonferroni.decide(scores, kPairsAt10Fps);
  EXPECT_DOUBLE_EQ(b.classes[kS].p, 0.2);
  EXPECT_FALSE(b.classes[kS].firing.fired());
  EXPECT_EQ(bonferroni.silent_detector_notes().size(), 2u);
}

// Min-P ranks whole calibration trajectories: bands that compare each pair with the
// calibration videos at that pair are refused, naming the band and the rules that take them.
TEST(Combination, MinPRefusesPerPairBands) {
  MetricBand s = step_band("frame_stats");
  s.statistic = wmfc::BandStatistic::kLast;
  for (double score : s.scores)
    s.trajectories.push_back({score});
  s.reference = wmfc::BandReference::kPair;
  s.index_pairs();
  MetricBand f = s;
  f.reference = wmfc::BandReference::kTrajectory;
  EXPECT_EQ(error_of([&] { combined(PValueCombination::kBonferroni, {s}, {f}, 0.9); }),
            "decision function: the frame_stats bands use different references (pair, "
            "trajectory)");
  f.reference = wmfc::BandReference::kPair;
  EXPECT_EQ(error_of([&] { combined(PValueCombination::kMinP, {s}, {f}, 0.9); }),
            "minp(frame_stats): the success band of 'frame_stats' compares each pair with the "
            "calibration videos at that pair (calibration.band_reference: pair); the min-P rule "
            "ranks whole calibration trajectories: use bonferroni or cauchy, or band_reference: "
            "trajectory");
  EXPECT_NO_THROW(combined(PValueCombination::kBonferroni, {s}, {f}, 0.9));
}

// Min-P is exact: a video exchangeable with the calibration videos (two correlated two-sided
// scores, one pair each, n = 19) gets p ≤ 2/20 with probability 2/20 = 0.1; Bonferroni's
// p-value, valid but conservative, does so less often. 4,000 seeded draws: the frequency's
// standard error is 0.005.
TEST(Combination, MinPIsExactWhereBonferroniIsConservative) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int trials = 4000, n = 19;
  int minp_rejects = 0, bonferroni_rejects = 0;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<std::pair<double, double>> draws;  // (latent_pred_error, reader), correlated
    for (int i = 0; i <= n; ++i) {
      const double common = normal(rng);
      draws.emplace_back(common + 0.5 * normal(rng), common + 0.5 * normal(rng));
    }
    std::vector<MetricBand> bands;
    for (const bool first : {true, false}) {
      std::vector<std::pair<std::string, double>> values;
      for (int i = 0; i < n; ++i)
        values.emplace_back("c" + std::to_string(i), first ? draws[i].first : draws[i].second);
      bands.push_back(wmfc::make_two_sided_band(first ? "latent_pred_error" : "reader", values,
                                                values, QuantileMethod::kConformal));
    }
    const std::vector<PerClass<std::vector<double>>> video = {
        PerClass<std::vector<double>>{{draws[n].first}, {draws[n].first}},
        PerClass<std::vector<double>>{{draws[n].second}, {draws[n].second}}};
    minp_rejects += combined(PValueCombination::kMinP, bands, bands, 0.9)
                        .decide(video, kPairsAt10Fps)
                        .classes[kS]
                        .p <= 0.1 + 1e-12;
    bonferroni_rejects += combined(PValueCombination::kBonferroni, bands, bands, 0.9)
                              .decide(video, kPairsAt10Fps)
                              .classes[kS]
                              .p <= 0.1 + 1e-12;
  }
  const double minp_rate = static_cast<double>(minp_rejects) / trials;
  const double bonferroni_rate = static_cast<double>(bonferroni_rejects) / trials;
  EXPECT_NEAR(minp_rate, 0.1, 0.02);
  EXPECT_LT(bonferroni_rate, minp_rate - 0.02);
}

TEST(Combination, MinPNeedsTheSameCalibrationVideos) {
  const MetricBand a = band_of_nine("latent_pred_error", [](int i) { return 1.0 * i; });
  std::vector<std::pair<std::string, double>> other;
  for (int i = 1; i <= 9; ++i)
    other.emplace_back("w" + std::to_string(i), i);
  const MetricBand b = wmfc::make_band("frame_stats", other, QuantileMethod::kConformal);
  EXPECT_EQ(error_of([&] {
              combined(PValueCombination::kMinP, {a, b}, {a, b}, 0.9);
            }),
            "minp(latent_pred_error+frame_stats): the success bands of 'latent_pred_error' and "
            "'frame_stats' were calibrated on other videos; the min-P rule ranks each calibration "
            "video's scores together, so they need the same ones");
  // Bonferroni needs no such thing.
  EXPECT_NO_THROW(combined(PValueCombination::kBonferroni, {a, b}, {a, b}, 0.9));
}

// Two scores under Bonferroni, by hand. Both bands 1..9 (success) and 10..90 (failure), n = 9,
// conformal rule at q = 0.8: k = ⌈10 · 0.8⌉ = 8, α = (9 − 8 + 1)/10 = 0.2. Success p-values:
// metric A's maximum 8.5 gives 2/10, B's 3.5 gives 7/10 → p_s = min(1, 2 · 0.2) = 0.4, inside;
// at the next pair A reaches 9.5 (p = 0.1) → p_s = 0.2 ≤ α: the success detector fires there.
TEST(Combination, BonferroniByHand) {
  const auto d = combined(
      PValueCombination::kBonferroni, {step_band("latent_pred_error"), step_band("frame_stats")},
      {step_band("latent_pred_error", 10.0), step_band("frame_stats", 10.0)}, 0.8);
  const auto v = d.decide({PerClass<std::vector<double>>{{8.5, 9.5, 1.0}, {5, 5, 5}},
                           PerClass<std::vector<double>>{{3.5, 3.5, 3.5}, {5, 5, 5}}},
                          kPairsAt10Fps);
  EXPECT_EQ(v.metric, "bonferroni(latent_pred_error+frame_stats)");
  EXPECT_EQ(v.classes[kS].firing.pair, 1);
  EXPECT_DOUBLE_EQ(v.classes[kS].firing.seconds, 0.2);
  EXPECT_DOUBLE_EQ(v.classes[kS].p, 0.2);
  EXPECT_DOUBLE_EQ(v.classes[kS].score, -std::log(0.2));
  EXPECT_FALSE(v.classes[kF].firing.fired());  // both failure maxima 5 < 10: p_f = 1
  EXPECT_DOUBLE_EQ(v.classes[kF].p, 1.0);
  EXPECT_EQ(v.at_end, VideoClass::kFailure);
  EXPECT_FALSE(v.undecided);
  EXPECT_EQ(v.detection.pair, 1);
  // Its per_video.csv row says the same through the rows' rule (score > eta).
  wmfc::ManifestEntry entry;
  entry.id = "v1";
  entry.fps = 10.0;
  const wmfc::PerVideoRow row = wmfc::per_video_row(entry, v);
  EXPECT_TRUE(row.fired(kS));
  EXPECT_FALSE(row.fired(kF));
  EXPECT_NEAR(row.classes[kS].eta, -std::log(0.2), 1e-8);
  EXPECT_TRUE(std::isnan(row.classes[kS].min));
}

TEST(Combination, RejectsMismatchedInput) {
  const auto d = combined(
      PValueCombination::kBonferroni, {step_band("latent_pred_error"), step_band("frame_stats")},
      {step_band("latent_pred_error", 10.0), step_band("frame_stats", 10.0)}, 0.8);
  EXPECT_EQ(error_of([&] {
              d.decide({PerClass<std::vector<double>>{{1.0}, {1.0}}}, kPairsAt10Fps);
            }),
            "bonferroni(latent_pred_error+frame_stats): scores of 1 metrics, expected 2");
  EXPECT_EQ(error_of([&] {
              d.decide({PerClass<std::vector<double>>{{1.0, 2.0}, {1.0, 2.0}},
                        PerClass<std::vector<double>>{{1.0}, {1.0}}},
                       kPairsAt10Fps);
            }),
            "bonferroni(latent_pred_error+frame_stats): frame_stats scored 1 frame pairs under "
            "the success model, latent_pred_error 2 under the success model; expected the same, "
            "non-zero number");
  // Decision functions at two levels cannot be combined.
  std::vector<DecisionFunction> functions;
  functions.emplace_back(
      PerClass<MetricBand>{step_band("latent_pred_error"), step_band("latent_pred_error", 10.0)},
      0.8);
  functions.emplace_back(
      PerClass<MetricBand>{step_band("frame_stats"), step_band("frame_stats", 10.0)}, 0.9);
  EXPECT_THROW(CombinedDecisionFunction(
                   wmfc::parse_combination("cauchy(latent_pred_error + frame_stats)"), functions),
               wmfc::RuntimeError);
}

TEST(Combination, EvalOptions) {
  const auto o = eval_options(
      "eval:\n  combinations: ['bonferroni(frame_stats + latent_pred_error)', "
      "'cauchy(frame_stats+l2_to_mean)']\n  detector: 'cauchy(frame_stats + l2_to_mean)'\n");
  ASSERT_EQ(o.combinations.size(), 2u);
  EXPECT_EQ(o.combinations[0].key(), "bonferroni(frame_stats+latent_pred_error)");
  EXPECT_EQ(o.detector, "cauchy(frame_stats+l2_to_mean)");  // the key, spaces dropped
  EXPECT_TRUE(eval_options("seed: 1\n").combinations.empty());
  EXPECT_EQ(error_of([] { eval_options("eval:\n  combinations: ['max(frame_stats)']\n"); }),
            "t.yaml:2: eval.combinations: combination 'max(frame_stats)': unknown rule 'max' "
            "(expected bonferroni, cauchy or minp)");
  EXPECT_EQ(
      error_of([] { eval_options("eval:\n  detector: 'cauchy(frame_stats + l2_to_mean)'\n"); }),
      "t.yaml:2: eval.detector: 'cauchy(frame_stats+l2_to_mean)' is not among "
      "eval.combinations");
  // eval.undecided: the larger p-value by default, or a model class (the tables' wording too).
  EXPECT_EQ(eval_options("seed: 1\n").tables.undecided_as, std::nullopt);
  EXPECT_EQ(eval_options("eval:\n  undecided: pvalue\n").tables.undecided_as, std::nullopt);
  EXPECT_EQ(eval_options("eval:\n  undecided: failure\n").tables.undecided_as,
            std::optional<VideoClass>(VideoClass::kFailure));
  EXPECT_EQ(error_of([] { eval_options("eval:\n  undecided: ood\n"); }),
            "t.yaml:2: eval.undecided: must be one of pvalue|success|failure, got 'ood'");
}

// A combination reads (0,0) as its metrics' functions do (eval.undecided), and refuses functions
// that read it differently.
TEST(Combination, AClassNamedBeforehandReadsTheUndecided) {
  const auto band = [](const std::string& metric) {
    std::vector<std::pair<std::string, double>> scores;
    for (int i = 1; i <= 9; ++i)
      scores.emplace_back("c" + std::to_string(i), i);
    return wmfc::make_band(metric, scores, QuantileMethod::kEmpirical);
  };
  std::vector<DecisionFunction> functions;
  for (const std::string metric : {"frame_stats", "latent_pred_error"})
    functions.emplace_back(PerClass<MetricBand>{band(metric), band(metric)}, 0.9);
  const wmfc::PairTiming timing{10.0, 1};
  // Inside both bands on both metrics; the success band's p-values are the larger.
  const std::vector<PerClass<std::vector<double>>> scores = {{{1.0, 1.0}, {5.0, 5.0}},
                                                             {{1.0, 1.0}, {5.0, 5.0}}};
  const Combination combination =
      wmfc::parse_combination("bonferroni(frame_stats+latent_pred_error)");
  const auto by_p = CombinedDecisionFunction(combination, functions).decide(scores, timing);
  EXPECT_TRUE(by_p.undecided);
  EXPECT_EQ(by_p.at_end, VideoClass::kSuccess);
  functions[0].set_undecided_as(VideoClass::kFailure);
  EXPECT_EQ(error_of([&] { CombinedDecisionFunction(combination, functions); }),
            "bonferroni(frame_stats+latent_pred_error): 'frame_stats' reads (0,0) as failure, "
            "'latent_pred_error' by the larger p-value; a combination needs one reading "
            "(eval.undecided)");
  functions[1].set_undecided_as(VideoClass::kFailure);
  const CombinedDecisionFunction combined(combination, functions);
  EXPECT_EQ(combined.undecided_as(), std::optional<VideoClass>(VideoClass::kFailure));
  const auto cautious = combined.decide(scores, timing);
  EXPECT_TRUE(cautious.undecided);
  EXPECT_EQ(cautious.at_end, VideoClass::kFailure);
  EXPECT_EQ(cautious.classes[VideoClass::kSuccess].p, by_p.classes[VideoClass::kSuccess].p);
}

// The Bonferroni combination of two two-sided scores at q = 0.9, empirical rule: its smallest
// p-value is 2 · 2/(n+1) and its level α = (n − ⌈0.9n⌉ + 1)/(n + 1). With n = 29 (α = 3/30) no
// video can make it fire, however far beyond every calibration trajectory: the notes say so for
// each class. With n = 30 (α = 4/31 = the smallest p-value) such a video fires it, and there is
// no note. The Cauchy rule's smallest p-value is the metrics' own (2/(n+1)), so it can fire.
TEST(Combination, SilentDetectorNotes) {
  const auto band = [](const std::string& metric, int n) {
    std::vector<std::pair<std::string, double>> maxima, minima;
    for (int i = 1; i <= n; ++i) {
      maxima.emplace_back("c" + std::to_string(i), i);
      minima.emplace_back("c" + std::to_string(i), -i);
    }
    return wmfc::make_two_sided_band(metric, maxima, minima, QuantileMethod::kEmpirical);
  };
  // Far above every calibration maximum, on both scores and under both models.
  const std::vector<PerClass<std::vector<double>>> beyond(
      2, PerClass<std::vector<double>>{{1000.0, 1000.0}, {1000.0, 1000.0}});
  for (const int n : {29, 30}) {
    const auto d =
        combined(PValueCombination::kBonferroni, {band("reader", n), band("latent_pred_error", n)},
                 {band("reader", n), band("latent_pred_error", n)}, 0.9);
    const auto v = d.decide(beyond, kPairsAt10Fps);
    EXPECT_DOUBLE_EQ(v.classes[kS].p, 4.0 / (n + 1));
    const bool fires = n == 30;
    EXPECT_EQ(v.classes[kS].firing.fired(), fires) << n;
    EXPECT_EQ(v.classes[kF].firing.fired(), fires) << n;
    EXPECT_EQ(d.silent_detector_notes().size(), fires ? 0u : 2u) << n;
  }
  const auto d =
      combined(PValueCombination::kBonferroni, {band("reader", 29), band("latent_pred_error", 29)},
               {band("reader", 29), band("latent_pred_error", 29)}, 0.9);
  EXPECT_EQ(d.silent_detector_notes().front(),
            "bonferroni(reader+latent_pred_error) at q = 0.9: its success detector can never "
            "fire (29 calibration videos, two-sided: the smallest p-value a video can get is "
            "0.133, above the level 0.1), and the (0,0) rule reads every video it would reject");
  const auto cauchy =
      combined(PValueCombination::kCauchy, {band("reader", 29), band("latent_pred_error", 29)},
               {band("reader", 29), band("latent_pred_error", 29)}, 0.9);
  EXPECT_TRUE(cauchy.silent_detector_notes().empty());
  EXPECT_TRUE(cauchy.decide(beyond, kPairsAt10Fps).classes[kS].firing.fired());
}

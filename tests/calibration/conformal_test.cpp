#include "calibration/conformal.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "core/errors.h"
#include "tests/calibration/test_helpers.h"

using wmfc::combine_p_values;
using wmfc::conformal_p_value;
using wmfc::conformal_threshold;
using wmfc::QuantileMethod;
using wmfc::threshold_rank;
using wmfc::testing::error_of;

namespace {

constexpr QuantileMethod kConformal = QuantileMethod::kConformal;
constexpr QuantileMethod kEmpirical = QuantileMethod::kEmpirical;

// s_i = 0.5 i for i = 1..n, handed over in shuffled-then-sorted form, so s_(k) = 0.5 k.
std::vector<double> half_steps(int n) {
  std::vector<double> s(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    s[static_cast<std::size_t>(i)] = 0.5 * (i + 1);
  std::mt19937 rng(7);
  std::shuffle(s.begin(), s.end(), rng);
  std::sort(s.begin(), s.end());
  return s;
}

}  // namespace

TEST(RobustCeil, IgnoresFloatingNoiseAboveIntegers) {
  EXPECT_EQ(wmfc::robust_ceil((45 + 1) * 0.9), 42);  // 41.4
  EXPECT_EQ(wmfc::robust_ceil((9 + 1) * 0.9), 9);
  volatile double q = 0.55;  // no constant folding
  const double x = (99 + 1) * q;
  EXPECT_GT(x, 55.0);  // 55.00000000000001 in binary
  EXPECT_EQ(wmfc::robust_ceil(x), 55);
  EXPECT_EQ(wmfc::robust_ceil((89 + 1) * 0.7), 63);  // 62.99999999999999 stays 63
  EXPECT_EQ(wmfc::robust_ceil((19 + 1) * 0.95), 19);
  EXPECT_EQ(wmfc::robust_ceil(3.0), 3);
  EXPECT_EQ(wmfc::robust_ceil(3.001), 4);
}

// Hand-computed ranks k: conformal ceil((n+1)q), empirical ceil(nq).
TEST(ThresholdRank, HandComputedCases) {
  struct Case {
    int n;
    double q;
    std::int64_t conformal, empirical;
  };
  const Case cases[] = {
      {5, 0.90, 6, 5},     {5, 0.95, 6, 5},       {5, 1.00, 6, 5},    {5, 0.50, 3, 3},
      {45, 0.90, 42, 41},  {45, 0.95, 44, 43},    {45, 1.00, 46, 45}, {100, 0.90, 91, 90},
      {100, 0.95, 96, 95}, {100, 1.00, 101, 100}, {9, 0.90, 9, 9},    {19, 0.95, 19, 19},
      {37, 0.90, 35, 34},  {10, 0.01, 1, 1},      {99, 0.55, 55, 55},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(threshold_rank(c.n, c.q, kConformal), c.conformal) << "n=" << c.n << " q=" << c.q;
    EXPECT_EQ(threshold_rank(c.n, c.q, kEmpirical), c.empirical) << "n=" << c.n << " q=" << c.q;
  }
}

TEST(ConformalThreshold, IsTheExactOrderStatistic) {
  for (int n : {5, 45, 100}) {
    const auto s = half_steps(n);
    for (double q : {0.90, 0.95, 1.00}) {
      for (QuantileMethod m : {kConformal, kEmpirical}) {
        const auto t = conformal_threshold(s, q, m);
        const std::int64_t k = threshold_rank(n, q, m);
        EXPECT_EQ(t.rank, k);
        EXPECT_EQ(t.quantile, q);
        if (k > n) {
          EXPECT_TRUE(t.infinite()) << "n=" << n << " q=" << q;
          EXPECT_EQ(t.eta, std::numeric_limits<double>::infinity());
        } else {
          EXPECT_FALSE(t.infinite());
          EXPECT_EQ(t.eta, 0.5 * static_cast<double>(k)) << "n=" << n << " q=" << q;
        }
      }
    }
  }
  // Spelled out: n = 45, q = 0.9 → s_(42) = 21; empirical q = 1 → the maximum.
  EXPECT_EQ(conformal_threshold(half_steps(45), 0.9, kConformal).eta, 21.0);
  EXPECT_EQ(conformal_threshold(half_steps(45), 1.0, kEmpirical).eta, 22.5);
  EXPECT_EQ(conformal_threshold(half_steps(100), 0.95, kConformal).eta, 48.0);
  EXPECT_EQ(conformal_threshold(half_steps(9), 0.9, kConformal).eta, 4.5);  // finite: k = 9 = n
}

TEST(ConformalThreshold, TiesGiveTheTiedValue) {
  const std::vector<double> s = {1, 2, 2, 2, 3};
  EXPECT_EQ(conformal_threshold(s, 0.5, kConformal).eta, 2.0);  // k = 3
  EXPECT_EQ(conformal_threshold(s, 0.3, kConformal).eta, 2.0);  // k = ceil(1.8) = 2
  EXPECT_EQ(conformal_threshold(s, 0.2, kConformal).eta, 2.0);  // k = ceil(1.2) = 2
  EXPECT_EQ(conformal_threshold(s, 0.8, kConformal).eta, 3.0);  // k = ceil(4.8) = 5
  EXPECT_EQ(conformal_threshold(s, 0.1, kConformal).eta, 1.0);  // k = 1
}

// Too few scores for the level: +inf, and nothing logged here (bands.h infinite_threshold_notes
// summarises such thresholds once per cause).
TEST(ConformalThreshold, TooFewScoresGiveInfinityQuietly) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(8);
  auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("test", sink));
  const auto t = conformal_threshold(half_steps(18), 0.95, kConformal, "success/mahalanobis");
  spdlog::set_default_logger(previous);
  EXPECT_TRUE(t.infinite());
  EXPECT_EQ(t.rank, 19);
  EXPECT_TRUE(sink->last_formatted().empty());
  EXPECT_EQ(conformal_threshold(half_steps(19), 0.95, kConformal).eta, 9.5);  // k = 19 = n
}

TEST(ConformalThreshold, MinimumCalibrationSizes) {
  EXPECT_EQ(wmfc::min_calibration_size(0.90), 9);
  EXPECT_EQ(wmfc::min_calibration_size(0.95), 19);
  EXPECT_EQ(wmfc::min_calibration_size(0.99), 99);
  EXPECT_EQ(wmfc::min_calibration_size(0.5), 1);
}

TEST(ConformalThreshold, RejectsBadInput) {
  EXPECT_EQ(error_of([] { conformal_threshold({}, 0.9, kConformal, "failure/l2_to_mean"); }),
            "failure/l2_to_mean: no calibration scores");
  EXPECT_EQ(error_of([] {
              conformal_threshold({1, 3, 2}, 0.9, kConformal, "x");
            }),
            "x: calibration scores are not sorted ascending at index 2");
  EXPECT_EQ(error_of([] {
              conformal_threshold({1, NAN}, 0.9, kConformal, "x");
            }),
            "x: calibration score 1 is not finite (nan)");
  EXPECT_EQ(error_of([] { threshold_rank(5, 0.0, kConformal); }),
            "quantile must be in (0, 1], got 0");
  EXPECT_EQ(error_of([] { threshold_rank(5, 1.5, kEmpirical); }),
            "quantile must be in (0, 1], got 1.5");
  EXPECT_THROW(threshold_rank(5, 1.5, kEmpirical), wmfc::ConfigError);
}

TEST(ConformalPValue, CountsScoresAtLeastAsLarge) {
  const std::vector<double> s = {1, 2, 2, 2, 3};  // n = 5
  EXPECT_DOUBLE_EQ(conformal_p_value(s, 0.0), 6.0 / 6.0);
  EXPECT_DOUBLE_EQ(conformal_p_value(s, 1.0), 6.0 / 6.0);
  EXPECT_DOUBLE_EQ(conformal_p_value(s, 2.0), 5.0 / 6.0);  // ties count as "at least"
  EXPECT_DOUBLE_EQ(conformal_p_value(s, 2.5), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(conformal_p_value(s, 3.0), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(conformal_p_value(s, 10.0), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(conformal_p_value(s, INFINITY), 1.0 / 6.0);
  EXPECT_THROW(conformal_p_value(s, NAN), wmfc::DataError);
}

// A test score exceeds η = s_(k) iff its p-value is <= (n+1-k)/(n+1) (no ties): the two views
// of the conformal detector agree.
TEST(ConformalPValue, AgreesWithTheThreshold) {
  const auto s = half_steps(45);
  const auto t = conformal_threshold(s, 0.9, kConformal);
  for (double x = 0.0; x < 25.0; x += 0.25) {
    const bool fires = x > t.eta;
    const double p = conformal_p_value(s, x);
    EXPECT_EQ(fires, p <= (46.0 - 42.0) / 46.0 + 1e-12) << x;
  }
}

TEST(ScoreTest, NamesAndTailLevels) {
  EXPECT_STREQ(wmfc::to_string(wmfc::ScoreTest::kOneSided), "one_sided");
  EXPECT_STREQ(wmfc::to_string(wmfc::ScoreTest::kTwoSided), "two_sided");
  EXPECT_EQ(wmfc::parse_score_test("two_sided"), wmfc::ScoreTest::kTwoSided);
  EXPECT_FALSE(wmfc::parse_score_test("both"));
  EXPECT_EQ(wmfc::tail_level(0.9, wmfc::ScoreTest::kOneSided), 0.9);
  EXPECT_DOUBLE_EQ(wmfc::tail_level(0.9, wmfc::ScoreTest::kTwoSided), 0.95);
  EXPECT_EQ(wmfc::tail_level(1.0, wmfc::ScoreTest::kTwoSided), 1.0);
}

// The lower threshold counts the rank from the bottom: s_(n+1−k). n = 45 (0.5 … 22.5), level
// 0.95: conformal k = ceil(46 · 0.95) = 44 → s_(2) = 1.0; empirical k = ceil(42.75) = 43 →
// s_(3) = 1.5; level 1: empirical → the minimum, conformal → −inf.
TEST(LowerThreshold, IsTheOrderStatisticFromTheBottom) {
  const auto s = half_steps(45);
  const auto conformal = wmfc::lower_threshold(s, 0.95, kConformal);
  EXPECT_EQ(conformal.rank, 44);
  EXPECT_EQ(conformal.eta, 1.0);
  EXPECT_EQ(wmfc::lower_threshold(s, 0.95, kEmpirical).eta, 1.5);
  EXPECT_EQ(wmfc::lower_threshold(s, 1.0, kEmpirical).eta, 0.5);
  const auto none = wmfc::lower_threshold(s, 1.0, kConformal);
  EXPECT_TRUE(none.infinite());
  EXPECT_EQ(none.eta, -std::numeric_limits<double>::infinity());
  // Mirror image of the upper threshold of the negated scores.
  std::vector<double> negated;
  for (auto it = s.rbegin(); it != s.rend(); ++it)
    negated.push_back(-*it);
  for (double level : {0.5, 0.8, 0.95, 0.99}) {
    for (QuantileMethod m : {kConformal, kEmpirical}) {
      EXPECT_EQ(wmfc::lower_threshold(s, level, m).eta, -conformal_threshold(negated, level, m).eta)
          << level;
    }
  }
  EXPECT_EQ(error_of([] { wmfc::lower_threshold({}, 0.9, kConformal, "success/latent_std"); }),
            "success/latent_std: no calibration scores");
}

TEST(LowerPValue, CountsScoresAtMostAsLarge) {
  const std::vector<double> s = {1, 2, 2, 2, 3};  // n = 5
  EXPECT_DOUBLE_EQ(wmfc::conformal_lower_p_value(s, 0.5), 1.0 / 6.0);
  EXPECT_DOUBLE_EQ(wmfc::conformal_lower_p_value(s, 2.0), 5.0 / 6.0);  // ties count
  EXPECT_DOUBLE_EQ(wmfc::conformal_lower_p_value(s, 1.5), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(wmfc::conformal_lower_p_value(s, 9.0), 1.0);
  EXPECT_THROW(wmfc::conformal_lower_p_value(s, NAN), wmfc::DataError);
  // The nearer tail, doubled, capped at 1.
  EXPECT_DOUBLE_EQ(wmfc::two_sided_p_value(0.1, 0.7), 0.2);
  EXPECT_DOUBLE_EQ(wmfc::two_sided_p_value(0.9, 0.05), 0.1);
  EXPECT_DOUBLE_EQ(wmfc::two_sided_p_value(0.6, 0.8), 1.0);
}

// Two-sided conformal test at q = 0.9 on n = 45 scores (no ties): each tail at 0.95, k = 44, so
// the band is [s_(2), s_(44)] = [1, 22]; a score leaves it iff its two-sided p-value is
// <= 2 (n+1−k)/(n+1) = 4/46, the same detector seen both ways.
TEST(TwoSidedPValue, AgreesWithTheBand) {
  const auto s = half_steps(45);
  const double level = wmfc::tail_level(0.9, wmfc::ScoreTest::kTwoSided);
  const double upper = conformal_threshold(s, level, kConformal).eta;
  const double lower = wmfc::lower_threshold(s, level, kConformal).eta;
  EXPECT_EQ(upper, 22.0);
  EXPECT_EQ(lower, 1.0);
  for (double x = -1.0; x < 25.0; x += 0.25) {
    const bool fires = x > upper || x < lower;
    const double p =
        wmfc::two_sided_p_value(conformal_p_value(s, x), wmfc::conformal_lower_p_value(s, x));
    EXPECT_EQ(fires, p <= 4.0 / 46.0 + 1e-12) << x;
  }
}

// Golden values of the combination rules; the Cauchy ones from mpmath at 40 digits.
TEST(PValueCombination, BonferroniIsMTimesTheSmallestCappedAtOne) {
  using wmfc::PValueCombination;
  EXPECT_DOUBLE_EQ(combine_p_values(PValueCombination::kBonferroni, {0.02, 0.5, 0.9}), 0.06);
  EXPECT_DOUBLE_EQ(combine_p_values(PValueCombination::kBonferroni, {0.6, 0.9}), 1.0);
  EXPECT_DOUBLE_EQ(combine_p_values(PValueCombination::kBonferroni, {0.37}), 0.37);
}

TEST(PValueCombination, CauchyGoldenValues) {
  using wmfc::PValueCombination;
  const auto cauchy = [](std::vector<double> p) {
    return combine_p_values(PValueCombination::kCauchy, p);
  };
  // Equal p-values combine to themselves; p and 1 − p to 1/2.
  for (const double p : {0.001, 0.3, 0.9})
    EXPECT_NEAR(cauchy({p, p, p}), p, 1e-12 * p) << p;
  EXPECT_NEAR(cauchy({0.2, 0.8}), 0.5, 1e-12);
  EXPECT_NEAR(cauchy({0.01, 0.5}), 0.019980299664053647, 1e-15);
  EXPECT_NEAR(cauchy({0.2, 0.3, 0.9}), 0.6, 1e-12);
  // Small p without cancellation: 2e-12 to 9 digits.
  EXPECT_NEAR(cauchy({1e-12, 0.5}), 2e-12, 2e-22);
  EXPECT_NEAR(cauchy({1.0 - 1e-12, 0.5}), 1.0 - 2e-12, 1e-16);
  // A p-value of 1 outweighs the others.
  EXPECT_EQ(cauchy({1e-6, 1.0}), 1.0);
  EXPECT_DOUBLE_EQ(cauchy({0.25}), 0.25);
}

TEST(PValueCombination, NamesAndBadInput) {
  using wmfc::PValueCombination;
  EXPECT_STREQ(wmfc::to_string(PValueCombination::kBonferroni), "bonferroni");
  EXPECT_STREQ(wmfc::to_string(PValueCombination::kCauchy), "cauchy");
  EXPECT_EQ(wmfc::parse_p_value_combination("cauchy"), PValueCombination::kCauchy);
  EXPECT_EQ(wmfc::parse_p_value_combination("fisher"), std::nullopt);
  EXPECT_EQ(error_of([] { combine_p_values(PValueCombination::kCauchy, {}); }),
            "combining p-values: none given");
  EXPECT_EQ(error_of([] {
              combine_p_values(PValueCombination::kBonferroni, {0.5, 0.0});
            }),
            "combining p-values: each must be in (0, 1], got 0");
  EXPECT_EQ(error_of([] { combine_p_values(PValueCombination::kCauchy, {1.5}); }),
            "combining p-values: each must be in (0, 1], got 1.5");
  EXPECT_THROW(combine_p_values(PValueCombination::kCauchy, {NAN}), wmfc::DataError);
}

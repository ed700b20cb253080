// Split-conformal thresholds and p-values on per-trajectory scores (DESIGN §4 "Conformal
// threshold", "Beyond the paper").
//
// Scores: higher = more anomalous. For n calibration scores sorted s_(1) <= ... <= s_(n) and a
// level q = 1 - alpha the threshold is the exact order statistic eta = s_(k), never an interpolated
// quantile (Angelopoulos & Bates, "A Gentle Introduction to Conformal Prediction", §1):
//   conformal: k = ceil((n+1) q); k > n → eta = +inf (a warning: too few calibration videos)
//   empirical: k = max(1, ceil(n q)); q = 1 → the maximum (the paper's 100 % rows)
// A two-sided test adds a lower threshold on the trajectory minima, the same rank counted from the
// bottom, each tail at level (1+q)/2; its p-value is the nearer tail's, doubled.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace wmfc {

enum class QuantileMethod { kConformal, kEmpirical };

const char* to_string(QuantileMethod method);  // "conformal" | "empirical"
std::optional<QuantileMethod> parse_quantile_method(const std::string& text);

// Which tails of the calibration scores a detector tests:
//   kOneSided (the paper): the trajectory maximum against an upper threshold at level q;
//   kTwoSided: also the trajectory minimum against a lower threshold, each tail at level (1+q)/2
//     (α/2 per tail, a Bonferroni split), for scores a condition can push down as well as up.
enum class ScoreTest { kOneSided, kTwoSided };
const char* to_string(ScoreTest test);  // "one_sided" | "two_sided"
std::optional<ScoreTest> parse_score_test(const std::string& text);
// Level of each tail's order statistic: q (one-sided) or (1+q)/2 (two-sided).
double tail_level(double q, ScoreTest test);

// ceil(x) that ignores floating-point noise just above an integer: (99+1)*0.55 evaluates to
// 55.00000000000001 and must give 55, while (45+1)*0.9 = 41.4 gives 42. Relative tolerance 1e-9.
std::int64_t robust_ceil(double x);

// The 1-based rank k of the order statistic used as threshold; may exceed n (conformal only).
// Throws ConfigError unless 0 < q <= 1, DataError unless n >= 1.
std::int64_t threshold_rank(std::int64_t n, double q, QuantileMethod method);

// Smallest n for which the conformal rank ceil((n+1) q) is <= n (the threshold is finite).
std::int64_t min_calibration_size(double q);

struct ConformalThreshold {
  double quantile = 0.0;
  std::int64_t rank = 0;  // k, 1-based; > n when infinite
  double eta = 0.0;       // s_(k), or +inf when k > n
  bool infinite() const;
};

// `sorted_scores`: ascending, finite, non-empty (DataError otherwise, naming the band `what`, e.g.
// "success/latent_pred_error"). A +inf threshold is not logged here: infinite_threshold_notes
// (bands.h) summarises them per cause.
ConformalThreshold conformal_threshold(const std::vector<double>& sorted_scores, double q,
                                       QuantileMethod method, std::string_view what = {});

// The lower threshold at `level`: the rank k of conformal_threshold counted from the bottom,
// η_lo = s_(n+1−k), and −inf when k > n. A score fires the lower tail when it is < η_lo.
ConformalThreshold lower_threshold(const std::vector<double>& sorted_scores, double level,
                                   QuantileMethod method, std::string_view what = {});

// Conformal p-value p = (1 + #{i: s_i >= s}) / (n + 1), in [1/(n+1), 1]. Larger = more typical.
double conformal_p_value(const std::vector<double>& sorted_scores, double s);
// The lower tail's: p = (1 + #{i: s_i <= s}) / (n + 1).
double conformal_lower_p_value(const std::vector<double>& sorted_scores, double s);
// Two-sided p-value from the nearer tail, doubled and capped: min(1, 2 min(p_upper, p_lower)).
double two_sided_p_value(double p_upper, double p_lower);

// How several conformal p-values of one trajectory (one per score, computed on the same
// calibration videos, so dependent) become one, valid under any dependence:
//   kBonferroni: p = min(1, m · min_j p_j);
//   kCauchy (Liu & Xie 2020, "Cauchy combination test"): T = (1/m) Σ_j tan((1/2 − p_j) π),
//     p = 1/2 − arctan(T)/π; exact for independent p-values, asymptotically valid under dependence,
//     and less conservative than Bonferroni when several scores agree. A p-value of 1 (a
//     trajectory as typical as every calibration one) makes T = −inf and the combination 1:
//     under this rule one such score outweighs the others, under Bonferroni it does not.
// Both are non-increasing in each p_j, so a running combination of running p-values is too.
//   kMinP (Westfall & Young 1993, the min-P test): the smallest p_j is the statistic, and its own
//     conformal p-value against the calibration videos' smallest p-values is the combination
//     (eval/combination.h computes it): exact under exchangeability, with the resolution
//     1/(n+1) of one score rather than Bonferroni's m/(n+1). combine_p_values gives the
//     statistic, min_j p_j, which is not a p-value on its own.
enum class PValueCombination { kBonferroni, kCauchy, kMinP };
const char* to_string(PValueCombination rule);  // "bonferroni" | "cauchy" | "minp"
std::optional<PValueCombination> parse_p_value_combination(const std::string& text);
// `p_values`: non-empty, each in (0, 1] (DataError otherwise). One p-value is returned as it is.
double combine_p_values(PValueCombination rule, const std::vector<double>& p_values);

// Throws DataError (naming `what`) unless `scores` is non-empty, finite and ascending.
void check_sorted_scores(const std::vector<double>& scores, std::string_view what);

}  // namespace wmfc

#include "calibration/conformal.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/errors.h"

namespace wmfc {

namespace {

std::string prefix(std::string_view what) {
  return what.empty() ? std::string("calibration scores") : std::string(what);
}

void check_quantile(double q) {
  if (!(q > 0.0 && q <= 1.0)) {
    throw ConfigError(fmt::format("quantile must be in (0, 1], got {}", q));
  }
}

}  // namespace

const char* to_string(QuantileMethod method) {
  return method == QuantileMethod::kConformal ? "conformal" : "empirical";
}

std::optional<QuantileMethod> parse_quantile_method(const std::string& text) {
  if (text == "conformal") return QuantileMethod::kConformal;
  if (text == "empirical") return QuantileMethod::kEmpirical;
  return std::nullopt;
}

const char* to_string(ScoreTest test) {
  return test == ScoreTest::kOneSided ? "one_sided" : "two_sided";
}

std::optional<ScoreTest> parse_score_test(const std::string& text) {
  if (text == "one_sided") return ScoreTest::kOneSided;
  if (text == "two_sided") return ScoreTest::kTwoSided;
  return std::nullopt;
}

double tail_level(double q, ScoreTest test) {
  return test == ScoreTest::kOneSided ? q : 0.5 * (1.0 + q);
}

std::int64_t robust_ceil(double x) {
  const double tolerance = 1e-9 * std::max(1.0, std::fabs(x));
  return static_cast<std::int64_t>(std::ceil(x - tolerance));
}

std::int64_t threshold_rank(std::int64_t n, double q, QuantileMethod method) {
  check_quantile(q);
  if (n < 1) throw DataError("conformal threshold needs at least one calibration score, got 0");
  const double nd = static_cast<double>(n);
  if (method == QuantileMethod::kConformal) return robust_ceil((nd + 1.0) * q);
  return std::max<std::int64_t>(1, robust_ceil(nd * q));
}

std::int64_t min_calibration_size(double q) {
  check_quantile(q);
  if (q == 1.0) return std::numeric_limits<std::int64_t>::max();
  // (n+1) q <= n  <=>  n >= q / (1-q); step up past rounding at the boundary.
  auto n = std::max<std::int64_t>(1, robust_ceil(q / (1.0 - q)) - 1);
  while (threshold_rank(n, q, QuantileMethod::kConformal) > n)
    ++n;
  return n;
}

bool ConformalThreshold::infinite() const {
  return std::isinf(eta);
}

void check_sorted_scores(const std::vector<double>& scores, std::string_view what) {
  if (scores.empty()) throw DataError(prefix(what) + ": no calibration scores");
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (!std::isfinite(scores[i])) {
      throw DataError(prefix(what) + ": calibration score " + std::to_string(i) +
                      " is not finite (" + fmt::format("{}", scores[i]) + ")");
    }
    if (i > 0 && scores[i] < scores[i - 1]) {
      throw DataError(prefix(what) + ": calibration scores are not sorted ascending at index " +
                      std::to_string(i));
    }
  }
}

ConformalThreshold conformal_threshold(const std::vector<double>& sorted_scores, double q,
                                       QuantileMethod method, std::string_view what) {
  check_sorted_scores(sorted_scores, what);
  const auto n = static_cast<std::int64_t>(sorted_scores.size());
  ConformalThreshold out;
  out.quantile = q;
  out.rank = threshold_rank(n, q, method);
  out.eta = out.rank > n ? std::numeric_limits<double>::infinity()
                         : sorted_scores[static_cast<std::size_t>(out.rank - 1)];
  return out;
}

ConformalThreshold lower_threshold(const std::vector<double>& sorted_scores, double level,
                                   QuantileMethod method, std::string_view what) {
  check_sorted_scores(sorted_scores, what);
  const auto n = static_cast<std::int64_t>(sorted_scores.size());
  ConformalThreshold out;
  out.quantile = level;
  out.rank = threshold_rank(n, level, method);
  out.eta = out.rank > n ? -std::numeric_limits<double>::infinity()
                         : sorted_scores[static_cast<std::size_t>(n - out.rank)];
  return out;
}

double conformal_lower_p_value(const std::vector<double>& sorted_scores, double s) {
  check_sorted_scores(sorted_scores, {});
  if (std::isnan(s)) throw DataError("conformal p-value of a NaN score");
  const auto at_most = static_cast<double>(
      std::upper_bound(sorted_scores.begin(), sorted_scores.end(), s) - sorted_scores.begin());
  return (1.0 + at_most) / (static_cast<double>(sorted_scores.size()) + 1.0);
}

double two_sided_p_value(double p_upper, double p_lower) {
  return std::min(1.0, 2.0 * std::min(p_upper, p_lower));
}

double conformal_p_value(const std::vector<double>& sorted_scores, double s) {
  check_sorted_scores(sorted_scores, {});
  if (std::isnan(s)) throw DataError("conformal p-value of a NaN score");
  const auto first_at_least = std::lower_bound(sorted_scores.begin(), sorted_scores.end(), s);
  const auto at_least = static_cast<double>(sorted_scores.end() - first_at_least);
  return (1.0 + at_least) / (static_cast<double>(sorted_scores.size()) + 1.0);
}

const char* to_string(PValueCombination rule) {
  switch (rule) {
    case PValueCombination::kBonferroni:
      return "bonferroni";
    case PValueCombination::kCauchy:
      return "cauchy";
    case PValueCombination::kMinP:
      return "minp";
  }
  return "?";
}

std::optional<PValueCombination> parse_p_value_combination(const std::string& text) {
  if (text == "bonferroni") return PValueCombination::kBonferroni;
  if (text == "cauchy") return PValueCombination::kCauchy;
  if (text == "minp") return PValueCombination::kMinP;
  return std::nullopt;
}

double combine_p_values(PValueCombination rule, const std::vector<double>& p_values) {
  if (p_values.empty()) throw DataError("combining p-values: none given");
  for (const double p : p_values) {
    if (!(p > 0.0 && p <= 1.0)) {
      throw DataError(fmt::format("combining p-values: each must be in (0, 1], got {}", p));
    }
  }
  if (p_values.size() == 1) return p_values.front();
  if (rule == PValueCombination::kMinP) return *std::min_element(p_values.begin(), p_values.end());
  const auto m = static_cast<double>(p_values.size());
  if (rule == PValueCombination::kBonferroni) {
    return std::min(1.0, m * *std::min_element(p_values.begin(), p_values.end()));
  }
  // tan((1/2 − p)π) as cot(pπ) below 1/2 and −cot((1 − p)π) above, exact for p near 0 or 1; p = 1
  // gives −inf, and the combination is then 1.
  const double pi = std::acos(-1.0);
  double t = 0.0;
  for (const double p : p_values)
    t += p < 0.5 ? 1.0 / std::tan(p * pi) : -1.0 / std::tan((1.0 - p) * pi);
  t /= m;
  // 1/2 − arctan(T)/π = arctan(1/T)/π for T > 0, without the cancellation of small p.
  const double p = t > 0.0 ? std::atan(1.0 / t) / pi : 0.5 - std::atan(t) / pi;
  return std::clamp(p, std::numeric_limits<double>::min(), 1.0);
}

}  // namespace wmfc

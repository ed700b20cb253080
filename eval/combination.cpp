#include "eval/combination.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "calibration/scores.h"
#include "core/errors.h"

namespace wmfc {
namespace {

std::string trimmed(const std::string& text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

// The level α = (n − k + 1)/(n + 1) of the rank k of `rule` at q (header).
double combination_alpha(std::int64_t n, double q, QuantileMethod rule) {
  return static_cast<double>(n - threshold_rank(n, q, rule) + 1) / static_cast<double>(n + 1);
}

// −ln α′ for that level, with α′ = α (1 + 1e-9): p ≤ α read without rounding noise (a p-value of
// 4/46 against a level computed as (46 − 42)/46). +inf when k > n (the conformal rule with too few
// videos): never fires.
ConformalThreshold combination_eta(std::int64_t n, double q, QuantileMethod rule) {
  ConformalThreshold out;
  out.quantile = q;
  out.rank = threshold_rank(n, q, rule);
  const double alpha = combination_alpha(n, q, rule);
  out.eta = alpha > 0.0 ? -std::log(alpha * (1.0 + 1e-9)) : std::numeric_limits<double>::infinity();
  return out;
}

}  // namespace

std::string Combination::key() const {
  std::string out = std::string(to_string(rule)) + "(";
  for (std::size_t i = 0; i < metrics.size(); ++i)
    out += (i ? "+" : "") + metrics[i];
  return out + ")";
}

bool is_combination_key(const std::string& text) {
  return text.find('(') != std::string::npos;
}

Combination parse_combination(const std::string& text) {
  const auto fail = [&](const std::string& why) {
    throw ConfigError("combination '" + text + "': " + why);
  };
  const std::string t = trimmed(text);
  const auto open = t.find('(');
  if (open == std::string::npos || t.back() != ')' || t.find('(', open + 1) != std::string::npos) {
    fail("expected rule(metric+metric+…), e.g. bonferroni(frame_stats+latent_pred_error)");
  }
  Combination c;
  const std::string rule = trimmed(t.substr(0, open));
  const auto parsed = parse_p_value_combination(rule);
  if (!parsed) fail("unknown rule '" + rule + "' (expected bonferroni, cauchy or minp)");
  c.rule = *parsed;
  const std::string inside = t.substr(open + 1, t.size() - open - 2);
  std::size_t start = 0;
  while (true) {
    const auto plus = inside.find('+', start);
    const std::string metric = trimmed(inside.substr(start, plus - start));
    if (metric.empty()) fail("a metric is missing");
    if (!parse_metric(metric)) fail("unknown metric '" + metric + "'");
    if (std::find(c.metrics.begin(), c.metrics.end(), metric) != c.metrics.end()) {
      fail("'" + metric + "' appears twice");
    }
    c.metrics.push_back(metric);
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  return c;
}

CombinedDecisionFunction::CombinedDecisionFunction(Combination combination,
                                                   std::vector<DecisionFunction> functions)
    : combination_(std::move(combination)),
      key_(combination_.key()),
      functions_(std::move(functions)) {
  if (combination_.metrics.empty()) throw RuntimeError("a combination of no metrics");
  if (functions_.size() != combination_.metrics.size()) {
    throw RuntimeError(fmt::format("{}: {} decision functions for {} metrics", key_,
                                   functions_.size(), combination_.metrics.size()));
  }
  for (std::size_t i = 0; i < functions_.size(); ++i) {
    if (functions_[i].metric() != combination_.metrics[i]) {
      throw RuntimeError(fmt::format("{}: decision function {} is for '{}', expected '{}'", key_, i,
                                     functions_[i].metric(), combination_.metrics[i]));
    }
    const DecisionFunction& first = functions_.front();
    const DecisionFunction& f = functions_[i];
    if (f.quantile() != first.quantile() || f.method() != first.method() ||
        f.test() != first.test()) {
      throw RuntimeError(fmt::format(
          "{}: '{}' is decided at q = {} ({}, {}), '{}' at q = {} ({}, {}); a combination needs "
          "one level, rule and test",
          key_, first.metric(), first.quantile(), to_string(first.method()),
          to_string(first.test()), f.metric(), f.quantile(), to_string(f.method()),
          to_string(f.test())));
    }
    if (f.undecided_as() != first.undecided_as()) {
      const auto reading = [](const std::optional<VideoClass>& c) {
        return c ? std::string("as ") + to_string(*c) : std::string("by the larger p-value");
      };
      throw RuntimeError(fmt::format(
          "{}: '{}' reads (0,0) {}, '{}' {}; a combination needs one reading (eval.undecided)",
          key_, first.metric(), reading(first.undecided_as()), f.metric(),
          reading(f.undecided_as())));
    }
  }
  if (combination_.rule != PValueCombination::kMinP) return;
  for (VideoClass c : kModelClasses) {
    for (const DecisionFunction& f : functions_) {
      if (f.band(c).reference == BandReference::kPair) {
        throw ConfigError(fmt::format(
            "{}: the {} band of '{}' compares each pair with the calibration videos at that pair "
            "(calibration.band_reference: pair); the min-P rule ranks whole calibration "
            "trajectories: use bonferroni or cauchy, or band_reference: trajectory",
            key_, to_string(c), f.metric()));
      }
    }
  }
  for (VideoClass c : kModelClasses) {
    const MetricBand& first = functions_.front().band(c);
    JointCalibration& joint = joint_[c];
    for (const DecisionFunction& f : functions_) {
      const MetricBand& band = f.band(c);
      std::map<std::string, std::pair<double, double>> of_video;  // id → (maximum, minimum)
      for (std::size_t j = 0; j < band.videos.size(); ++j)
        of_video[band.videos[j]].first = band.scores[j];
      for (std::size_t j = 0; j < band.minima_videos.size(); ++j)
        of_video[band.minima_videos[j]].second = band.minima[j];
      const bool same_videos =
          of_video.size() == first.videos.size() &&
          std::all_of(first.videos.begin(), first.videos.end(),
                      [&](const std::string& id) { return of_video.count(id) == 1; });
      if (!same_videos) {
        throw RuntimeError(fmt::format(
            "{}: the {} bands of '{}' and '{}' were calibrated on other videos; the min-P rule "
            "ranks each calibration video's scores together, so they need the same ones",
            key_, to_string(c), first.metric, band.metric));
      }
      std::vector<double> maxima, minima;
      std::vector<std::int64_t> at_least, at_most;
      for (const std::string& id : first.videos) {
        const auto [maximum, minimum] = of_video.at(id);
        maxima.push_back(maximum);
        minima.push_back(minimum);
        at_least.push_back(band.scores.end() -
                           std::lower_bound(band.scores.begin(), band.scores.end(), maximum));
        at_most.push_back(std::upper_bound(band.minima.begin(), band.minima.end(), minimum) -
                          band.minima.begin());
      }
      joint.maxima.push_back(std::move(maxima));
      joint.minima.push_back(std::move(minima));
      joint.at_least.push_back(std::move(at_least));
      joint.at_most.push_back(std::move(at_most));
    }
  }
}

double CombinedDecisionFunction::min_p_value(VideoClass c, const std::vector<double>& maxima,
                                             const std::vector<double>& minima) const {
  const JointCalibration& calibration = joint_[c];
  const bool two_sided = functions_.front().test() == ScoreTest::kTwoSided;
  const std::size_t n = calibration.maxima.front().size();  // trajectory n is the video's
  const std::size_t metrics = calibration.maxima.size();
  const double all = static_cast<double>(n + 1);
  // Per trajectory, each metric's p-value · (n + 1) among the n + 1 (two-sided: the nearer
  // tail's, undoubled: the same order), ascending: T and the tie-breaking p-values after it. A
  // calibration video's count is its count among the calibration videos, plus one when the
  // video is as extreme; the video's is its conformal p-value's.
  std::vector<std::vector<std::int64_t>> keys(n + 1, std::vector<std::int64_t>(metrics));
  for (std::size_t i = 0; i < metrics; ++i) {
    const MetricBand& band = functions_[i].band(c);
    std::int64_t video = std::llround(conformal_p_value(band.scores, maxima[i]) * all);
    if (two_sided) {
      video = std::min<std::int64_t>(
          video, std::llround(conformal_lower_p_value(band.minima, minima[i]) * all));
    }
    keys[n][i] = video;
    for (std::size_t j = 0; j < n; ++j) {
      std::int64_t p = calibration.at_least[i][j] + (maxima[i] >= calibration.maxima[i][j]);
      if (two_sided) {
        p = std::min(p, calibration.at_most[i][j] + (minima[i] <= calibration.minima[i][j]));
      }
      keys[j][i] = p;
    }
  }
  for (std::vector<std::int64_t>& key : keys)
    std::sort(key.begin(), key.end());
  const std::vector<std::int64_t>& video = keys[n];
  const auto at_most = std::count_if(
      keys.begin(), keys.end(), [&](const std::vector<std::int64_t>& k) { return k <= video; });
  return static_cast<double>(at_most) / all;
}

std::vector<std::string> CombinedDecisionFunction::silent_detector_notes() const {
  std::vector<std::string> notes;
  const DecisionFunction& first = functions_.front();
  const bool two_sided = first.test() == ScoreTest::kTwoSided;
  for (VideoClass c : kModelClasses) {
    std::int64_t n = first.band(c).n();
    std::vector<double> smallest;
    for (const DecisionFunction& f : functions_) {
      n = std::min(n, f.band(c).n());
      const double p = (two_sided ? 2.0 : 1.0) / static_cast<double>(f.band(c).n() + 1);
      smallest.push_back(std::min(1.0, p));
    }
    const double p = combination_.rule == PValueCombination::kMinP
                         ? 1.0 / static_cast<double>(n + 1)
                         : combine_p_values(combination_.rule, smallest);
    const double alpha = combination_alpha(n, quantile(), first.method());
    if (p <= alpha * (1.0 + 1e-9)) continue;
    notes.push_back(fmt::format(
        "{} at q = {:g}: its {} detector can never fire ({} calibration videos, {}: the "
        "smallest p-value a video can get is {:.3g}, above the level {:.3g}), and the (0,0) rule "
        "reads every video it would reject",
        key_, quantile(), to_string(c), n, two_sided ? "two-sided" : "one-sided", p, alpha));
  }
  return notes;
}

VideoDecision CombinedDecisionFunction::decide(
    const std::vector<PerClass<std::vector<double>>>& pair_scores, const PairTiming& timing) const {
  if (pair_scores.size() != functions_.size()) {
    throw DataError(fmt::format("{}: scores of {} metrics, expected {}", key_, pair_scores.size(),
                                functions_.size()));
  }
  const std::size_t pairs = pair_scores.front()[kModelClasses.front()].size();
  for (std::size_t i = 0; i < pair_scores.size(); ++i) {
    for (const auto& [c, scores] : pair_scores[i]) {
      if (scores.size() != pairs || pairs == 0) {
        throw DataError(fmt::format(
            "{}: {} scored {} frame pairs under the {} model, {} {} under the {} model; "
            "expected the same, non-zero number",
            key_, functions_[i].metric(), scores.size(), to_string(c), functions_.front().metric(),
            pairs, to_string(kModelClasses.front())));
      }
    }
  }
  RunningCombination running(*this, timing);
  std::vector<PerClass<double>> scores(pair_scores.size());
  for (std::size_t t = 0; t < pairs; ++t) {
    for (std::size_t i = 0; i < pair_scores.size(); ++i) {
      for (auto [c, s] : scores[i])
        s = pair_scores[i][c][t];
    }
    running.push(scores);
  }
  return running.current();
}

RunningCombination::RunningCombination(const CombinedDecisionFunction& function,
                                       const PairTiming& timing)
    : function_(&function), timing_(timing) {
  for (const DecisionFunction& f : function.functions())
    metrics_.emplace_back(f, timing);
  const double never = std::numeric_limits<double>::quiet_NaN();
  const DecisionFunction& first = function.functions().front();
  d_.metric = function.key();
  d_.quantile = function.quantile();
  d_.method = first.method();
  d_.test = first.test();
  d_.undecided_as = function.undecided_as();
  for (auto [c, cd] : d_.classes) {
    cd.n = first.band(c).n();
    for (const DecisionFunction& f : function.functions())
      cd.n = std::min(cd.n, f.band(c).n());
    cd.eta = combination_eta(cd.n, d_.quantile, d_.method);
    cd.eta_conformal = combination_eta(cd.n, d_.quantile, QuantileMethod::kConformal);
    ConformalThreshold none;  // the combination has no lower threshold: p_c covers both tails
    none.quantile = d_.quantile;
    none.eta = -std::numeric_limits<double>::infinity();
    cd.eta_low = cd.eta_conformal_low = none;
    cd.min = never;
    cd.firing.seconds = never;
  }
  d_.detection.seconds = never;
}

void RunningCombination::push(const std::vector<PerClass<double>>& scores) {
  if (scores.size() != metrics_.size()) {
    throw DataError(fmt::format("{}: a frame pair with scores of {} metrics, expected {}",
                                d_.metric, scores.size(), metrics_.size()));
  }
  for (std::size_t i = 0; i < metrics_.size(); ++i)
    metrics_[i].push(scores[i]);
  const std::int64_t t = d_.pairs++;
  const PValueCombination rule = function_->combination().rule;
  std::vector<double> each(metrics_.size());
  std::vector<double> minima(metrics_.size());
  for (auto [c, cd] : d_.classes) {
    if (rule == PValueCombination::kMinP) {
      for (std::size_t i = 0; i < metrics_.size(); ++i) {
        each[i] = metrics_[i].current().classes[c].score;
        minima[i] = metrics_[i].current().classes[c].min;
      }
      cd.p = function_->min_p_value(c, each, minima);
    } else {
      for (std::size_t i = 0; i < metrics_.size(); ++i)
        each[i] = metrics_[i].current().classes[c].p;
      cd.p = combine_p_values(rule, each);
    }
    cd.score = 0.0 - std::log(cd.p);  // +0, not -0, at p = 1
  }
  advance_detectors(d_, t, timing_);
}

}  // namespace wmfc

#include "eval/decision.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/errors.h"

namespace wmfc {

const char* to_string(ClassReadout readout) {
  return readout == ClassReadout::kAtDetection ? "detection" : "end";
}

std::optional<ClassReadout> parse_class_readout(const std::string& text) {
  if (text == "detection") return ClassReadout::kAtDetection;
  if (text == "end") return ClassReadout::kAtEnd;
  return std::nullopt;
}

double PairTiming::seconds_of_pair(std::int64_t t) const {
  return static_cast<double>(frame_of_pair(t)) / fps;
}

VideoClass combine_detectors(const PerClass<bool>& fired, const PerClass<double>& p,
                             bool* undecided, std::optional<VideoClass> undecided_as) {
  // Γ: the classes whose band the trajectory is inside. With two classes, (0,0) is the case the
  // paper leaves open: the larger p-value says which calibration set the trajectory conforms to
  // better; a tie goes to the earlier class, success (NaN never wins). A class named
  // beforehand reads it instead, when the trajectory is inside that class's band.
  std::optional<VideoClass> best;
  int inside = 0;
  for (const auto [c, has_fired] : fired) {
    if (has_fired) continue;
    ++inside;
    if (!best || p[c] > p[*best]) best = c;
  }
  if (undecided) *undecided = inside > 1;
  if (inside > 1 && undecided_as && !fired[*undecided_as]) return *undecided_as;
  return best.value_or(VideoClass::kOod);
}

std::string undecided_wording(const std::optional<VideoClass>& undecided_as) {
  if (!undecided_as) return "labelled by the larger conformal p-value";
  return std::string("read as ") + to_string(*undecided_as) + " (eval.undecided)";
}

void advance_detectors(VideoDecision& d, std::int64_t t, const PairTiming& timing) {
  PerClass<bool> fired;
  PerClass<double> p;
  const double never = std::numeric_limits<double>::quiet_NaN();
  bool run_ended = false;  // only under `last`: a value came back inside its band
  for (auto [c, cd] : d.classes) {
    // Whether the trajectory so far is outside c's band, and since when: cd.firing is the first
    // pair of the run outside that reaches pair t. Under the extremes statistic the running
    // maximum and minimum are monotone, so a run never ends and the firing is the first
    // passage; under `last` the value can come back inside, which ends the run. One-sided,
    // η_lo = −inf never fires.
    const bool outside = leaves_band(cd.score, cd.min, cd.eta.eta, cd.eta_low.eta);
    if (!outside) {
      run_ended = run_ended || cd.firing.fired();
      cd.firing = Firing{};
      cd.firing.seconds = never;
    } else if (!cd.firing.fired()) {
      cd.firing.pair = t;
      cd.firing.frame = timing.frame_of_pair(t);
      cd.firing.seconds = timing.seconds_of_pair(t);
    }
    fired[c] = outside;
    p[c] = cd.p;
  }
  d.at_end = combine_detectors(fired, p, &d.undecided, d.undecided_as);
  // k̂: the earliest firing of the runs that reach pair t. Before it the reading is provisional;
  // at it the class is read from the detectors whose runs reaching pair t fired on that pair,
  // and it stands until k̂ moves or one of those runs ends (never, under the extremes
  // statistic).
  Firing first;
  first.seconds = never;
  for (const auto& [c, cd] : d.classes) {
    if (cd.firing.fired() && (!first.fired() || cd.firing.pair < first.pair)) first = cd.firing;
  }
  if (first.fired() && first.pair == d.detection.pair && !run_ended) return;
  d.detection = first;
  if (!first.fired()) {
    d.at_detection = d.at_end;
    return;
  }
  PerClass<bool> at_detection;
  for (const auto& [c, cd] : d.classes)
    at_detection[c] = cd.firing.pair == first.pair;
  d.at_detection = combine_detectors(at_detection, p, nullptr, d.undecided_as);
}

Action action_for(VideoClass decision) {
  switch (decision) {
    case VideoClass::kSuccess:
      return Action::kProceed;
    case VideoClass::kFailure:
      return Action::kRevisitLater;
    case VideoClass::kOod:
      break;
  }
  return Action::kZoomAndRetry;
}

const char* to_string(Action action) {
  switch (action) {
    case Action::kProceed:
      return "proceed";
    case Action::kRevisitLater:
      return "revisit_later";
    case Action::kZoomAndRetry:
      break;
  }
  return "zoom_and_retry";
}

DecisionFunction::DecisionFunction(PerClass<MetricBand> bands, double quantile)
    : bands_(std::move(bands)), quantile_(quantile) {
  const MetricBand& first = bands_[kModelClasses.front()];
  for (const auto& [c, band] : bands_) {
    if (band.metric != first.metric) {
      throw RuntimeError(fmt::format("decision function: {} band is for '{}', {} band for '{}'",
                                     to_string(kModelClasses.front()), first.metric, to_string(c),
                                     band.metric));
    }
    if (band.method != first.method) {
      throw RuntimeError("decision function: the " + first.metric +
                         " bands use different quantile methods (" + to_string(first.method) +
                         ", " + to_string(band.method) + ")");
    }
    if (band.test != first.test) {
      throw RuntimeError("decision function: the " + first.metric + " bands use different tests (" +
                         to_string(first.test) + ", " + to_string(band.test) + ")");
    }
    if (band.statistic != first.statistic) {
      throw RuntimeError("decision function: the " + first.metric +
                         " bands test different statistics (" + to_string(first.statistic) + ", " +
                         to_string(band.statistic) + ")");
    }
    if (band.reference != first.reference) {
      throw RuntimeError("decision function: the " + first.metric +
                         " bands use different references (" + to_string(first.reference) +
                         ", " + to_string(band.reference) + ")");
    }
  }
  for (auto [c, t] : thresholds_) {
    const MetricBand& band = bands_[c];
    t.eta = band.threshold(quantile_);
    t.eta_low = band.lower_threshold(quantile_);
    t.eta_conformal = band.threshold(quantile_, QuantileMethod::kConformal);
    t.eta_conformal_low = band.lower_threshold(quantile_, QuantileMethod::kConformal);
  }
}

VideoDecision DecisionFunction::decide(const PerClass<std::vector<double>>& pair_scores,
                                       const PairTiming& timing) const {
  const std::size_t pairs = pair_scores[kModelClasses.front()].size();
  bool same = pairs > 0;
  std::string counts;
  for (const auto& [c, scores] : pair_scores) {
    same = same && scores.size() == pairs;
    counts += (counts.empty() ? "" : " and ") + std::to_string(scores.size());
  }
  if (!same) {
    const std::string models =
        kModelClasses.size() == 2 ? "two" : std::to_string(kModelClasses.size());
    throw DataError(metric() + ": the " + models + " models scored " + counts +
                    " frame pairs; expected the same, non-zero number");
  }
  RunningDecision running(*this, timing);
  PerClass<double> scores;
  for (std::size_t t = 0; t < pairs; ++t) {
    for (auto [c, s] : scores)
      s = pair_scores[c][t];
    running.push(scores);
  }
  return running.current();
}

RunningDecision::RunningDecision(const DecisionFunction& function, const PairTiming& timing)
    : function_(&function), timing_(timing) {
  if (!(timing.fps > 0.0) || timing.skip < 1) {
    throw DataError(fmt::format("{}: frame timing needs fps > 0 and skip >= 1, got fps {}, skip {}",
                                function.metric(), timing.fps, timing.skip));
  }
  const double never = std::numeric_limits<double>::quiet_NaN();
  d_.metric = function.metric();
  d_.quantile = function.quantile();
  d_.method = function.method();
  d_.test = function.test();
  d_.undecided_as = function.undecided_as();
  for (auto [c, b] : banded_)
    b = BandedScores(function.band(c));
  for (auto [c, cd] : d_.classes) {
    static_cast<ClassThresholds&>(cd) = function.thresholds(c);
    cd.n = function.band(c).n();
    cd.firing.seconds = never;
  }
  d_.detection.seconds = never;
}

void RunningDecision::push(const PerClass<double>& scores) {
  for (const auto [c, s] : scores) {
    if (!std::isnan(s)) continue;
    std::string all;
    for (const auto [m, v] : scores)
      all += fmt::format("{}{} {}", all.empty() ? "" : ", ", to_string(m), v);
    throw DataError(
        fmt::format("{}: frame pair {} has a NaN score ({})", d_.metric, d_.pairs, all));
  }
  const std::int64_t t = d_.pairs++;
  for (auto [c, cd] : d_.classes) {
    const double s = last_[c] = banded_[c].push(scores[c]);
    // The trajectory's statistic so far (MetricBand::trajectory of the pairs pushed).
    const bool restart = t == 0 || function_->band(c).statistic == BandStatistic::kLast;
    cd.score = restart ? s : std::max(cd.score, s);
    cd.min = restart ? s : std::min(cd.min, s);
    const MetricBand& band = function_->band(c);
    if (band.reference == BandReference::kPair) {  // the band of pair t
      const double q = function_->quantile();
      cd.eta = band.threshold_at(t, q, band.method);
      cd.eta_low = band.lower_threshold_at(t, q, band.method);
      cd.eta_conformal = band.threshold_at(t, q, QuantileMethod::kConformal);
      cd.eta_conformal_low = band.lower_threshold_at(t, q, QuantileMethod::kConformal);
    }
    cd.p = band.p_value_at(t, cd.score, cd.min);
  }
  advance_detectors(d_, t, timing_);
}

}  // namespace wmfc

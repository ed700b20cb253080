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

VideoClass combine_detectors(bool d_success, bool d_failure, double p_success, double p_failure,
                             bool* undecided) {
  if (undecided) *undecided = !d_success && !d_failure;
  if (d_success && d_failure) return VideoClass::kOod;
  if (d_success) return VideoClass::kFailure;  // outside the success band only
  if (d_failure) return VideoClass::kSuccess;  // outside the failure band only
  // (0,0): inside both bands, which the paper leaves open. The larger p-value says which
  // calibration set the trajectory conforms to better; a tie goes to success.
  return p_failure > p_success ? VideoClass::kFailure : VideoClass::kSuccess;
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

DecisionFunction::DecisionFunction(MetricBand success, MetricBand failure, double quantile)
    : success_(std::move(success)), failure_(std::move(failure)), quantile_(quantile) {
  if (success_.metric != failure_.metric) {
    throw RuntimeError("decision function: success band is for '" + success_.metric +
                       "', failure band for '" + failure_.metric + "'");
  }
  if (success_.method != failure_.method) {
    throw RuntimeError("decision function: the " + success_.metric +
                       " bands use different quantile methods (" + to_string(success_.method) +
                       ", " + to_string(failure_.method) + ")");
  }
  if (success_.test != failure_.test) {
    throw RuntimeError("decision function: the " + success_.metric +
                       " bands use different tests (" + to_string(success_.test) + ", " +
                       to_string(failure_.test) + ")");
  }
  eta_success_ = success_.threshold(quantile_);
  eta_failure_ = failure_.threshold(quantile_);
  conformal_success_ = success_.threshold(quantile_, QuantileMethod::kConformal);
  conformal_failure_ = failure_.threshold(quantile_, QuantileMethod::kConformal);
  eta_low_success_ = success_.lower_threshold(quantile_);
  eta_low_failure_ = failure_.lower_threshold(quantile_);
  conformal_low_success_ = success_.lower_threshold(quantile_, QuantileMethod::kConformal);
  conformal_low_failure_ = failure_.lower_threshold(quantile_, QuantileMethod::kConformal);
}

VideoDecision DecisionFunction::decide(const std::vector<double>& pair_scores_success,
                                       const std::vector<double>& pair_scores_failure,
                                       const PairTiming& timing) const {
  if (pair_scores_success.size() != pair_scores_failure.size() || pair_scores_success.empty()) {
    throw DataError(success_.metric + ": the two models scored " +
                    std::to_string(pair_scores_success.size()) + " and " +
                    std::to_string(pair_scores_failure.size()) +
                    " frame pairs; expected the same, non-zero number");
  }
  RunningDecision running(*this, timing);
  for (std::size_t t = 0; t < pair_scores_success.size(); ++t) {
    running.push(pair_scores_success[t], pair_scores_failure[t]);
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
  d_.method = function.success_band().method;
  d_.eta_success = function.eta_success();
  d_.eta_failure = function.eta_failure();
  d_.test = function.test();
  d_.conformal_success = function.conformal_success();
  d_.conformal_failure = function.conformal_failure();
  d_.eta_low_success = function.eta_low_success();
  d_.eta_low_failure = function.eta_low_failure();
  d_.conformal_low_success = function.conformal_low_success();
  d_.conformal_low_failure = function.conformal_low_failure();
  d_.n_success = function.success_band().n();
  d_.n_failure = function.failure_band().n();
  d_.success.seconds = d_.failure.seconds = d_.detection.seconds = never;
}

void RunningDecision::push(double score_success, double score_failure) {
  if (std::isnan(score_success) || std::isnan(score_failure)) {
    throw DataError(fmt::format("{}: frame pair {} has a NaN score (success {}, failure {})",
                                d_.metric, d_.pairs, score_success, score_failure));
  }
  const std::int64_t t = d_.pairs++;
  d_.score_success = t == 0 ? score_success : std::max(d_.score_success, score_success);
  d_.score_failure = t == 0 ? score_failure : std::max(d_.score_failure, score_failure);
  d_.min_success = t == 0 ? score_success : std::min(d_.min_success, score_success);
  d_.min_failure = t == 0 ? score_failure : std::min(d_.min_failure, score_failure);
  // Both running statistics are monotone, so "has left the band by pair t" is a first passage.
  // One-sided, η_lo = −inf never fires.
  const auto fire = [&](Firing& firing, double running_max, double running_min, double eta,
                        double eta_low) {
    if (firing.fired() || !leaves_band(running_max, running_min, eta, eta_low)) return;
    firing.pair = t;
    firing.frame = timing_.frame_of_pair(t);
    firing.seconds = timing_.seconds_of_pair(t);
  };
  fire(d_.success, d_.score_success, d_.min_success, d_.eta_success.eta, d_.eta_low_success.eta);
  fire(d_.failure, d_.score_failure, d_.min_failure, d_.eta_failure.eta, d_.eta_low_failure.eta);
  d_.p_success = function_->success_band().p_value(d_.score_success, d_.min_success);
  d_.p_failure = function_->failure_band().p_value(d_.score_failure, d_.min_failure);

  d_.at_end = combine_detectors(d_.success.fired(), d_.failure.fired(), d_.p_success, d_.p_failure,
                                &d_.undecided);
  if (!d_.success.fired() && !d_.failure.fired()) {
    d_.at_detection = d_.at_end;
  } else if (!d_.detection.fired()) {
    // k̂ is this pair: read the class from the detectors that fire here (the running maxima
    // are non-decreasing, so a detector "fires at k̂" iff it has fired by then).
    d_.detection = d_.success.fired() ? d_.success : d_.failure;
    d_.at_detection =
        combine_detectors(d_.success.fired(), d_.failure.fired(), d_.p_success, d_.p_failure);
  }
}

}  // namespace wmfc

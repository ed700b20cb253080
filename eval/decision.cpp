#include "eval/decision.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "calibration/scores.h"
#include "core/errors.h"

namespace wmfc {

namespace {

Firing first_firing(const std::vector<double>& running, double eta, const PairTiming& timing) {
  Firing out;
  out.seconds = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t t = 0; t < running.size(); ++t) {
    if (running[t] > eta) {
      out.pair = static_cast<std::int64_t>(t);
      out.frame = timing.frame_of_pair(out.pair);
      out.seconds = timing.seconds_of_pair(out.pair);
      break;
    }
  }
  return out;
}

}  // namespace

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
  eta_success_ = conformal_threshold(success_.scores, quantile_, success_.method,
                                     "success/" + success_.metric);
  eta_failure_ = conformal_threshold(failure_.scores, quantile_, failure_.method,
                                     "failure/" + failure_.metric);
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
  if (!(timing.fps > 0.0) || timing.skip < 1) {
    throw DataError(fmt::format("{}: frame timing needs fps > 0 and skip >= 1, got fps {}, skip {}",
                                success_.metric, timing.fps, timing.skip));
  }
  VideoDecision d;
  d.metric = success_.metric;
  d.quantile = quantile_;
  d.method = success_.method;
  d.pairs = static_cast<std::int64_t>(pair_scores_success.size());
  d.eta_success = eta_success_;
  d.eta_failure = eta_failure_;
  d.n_success = success_.n();
  d.n_failure = failure_.n();

  const std::vector<double> max_s = running_max(pair_scores_success);
  const std::vector<double> max_f = running_max(pair_scores_failure);
  d.score_success = max_s.back();
  d.score_failure = max_f.back();
  d.p_success = success_.p_value(d.score_success);
  d.p_failure = failure_.p_value(d.score_failure);
  d.success = first_firing(max_s, eta_success_.eta, timing);
  d.failure = first_firing(max_f, eta_failure_.eta, timing);

  d.at_end = combine_detectors(d.success.fired(), d.failure.fired(), d.p_success, d.p_failure,
                               &d.undecided);
  if (!d.success.fired() && !d.failure.fired()) {
    d.detection = d.success;  // never
    d.at_detection = d.at_end;
  } else {
    const bool success_first =
        d.success.fired() && (!d.failure.fired() || d.success.pair <= d.failure.pair);
    d.detection = success_first ? d.success : d.failure;
    // The running maxima are non-decreasing, so a detector "fires at k̂" iff it fired by then.
    const std::int64_t k = d.detection.pair;
    const bool s_at_k = d.success.fired() && d.success.pair <= k;
    const bool f_at_k = d.failure.fired() && d.failure.pair <= k;
    d.at_detection = combine_detectors(s_at_k, f_at_k, d.p_success, d.p_failure);
  }
  return d;
}

}  // namespace wmfc

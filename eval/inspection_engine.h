// The engine of one inspection (pipeline/inspection.h `Inspection`, which `wmfc monitor`,
// `wmfc serve` and a robot's program drive), classifying it frame by frame: each arriving frame is
// resized to the model resolution and encoded; every completed frame pair is scored by both world
// models (calibration/scorer.h, the scoring `wmfc eval` uses) and fed to a RunningDecision
// (eval/decision.h) or, for a detector of several scores, a RunningCombination
// (eval/combination.h), the decisions `wmfc eval` uses, so a video monitored live and the same
// video evaluated offline reach the same decision at the same frame.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calibration/scorer.h"
#include "core/classes.h"
#include "eval/combination.h"
#include "eval/decision.h"
#include "models/tokenizer.h"

namespace wmfc {

// What decides an inspection: one metric's decision function (the paper's detector) or a
// combination of several scores. Immutable; engines share it.
class Decider {
 public:
  // Implicit: a metric's decision function is a detector as it is.
  Decider(DecisionFunction function);  // NOLINT(google-explicit-constructor)
  explicit Decider(CombinedDecisionFunction combination);

  // The metric's key or the combination's ("bonferroni(reader+latent_pred_error)").
  const std::string& key() const;
  // The metrics each pair is scored by, in the combination's order (one for a single metric).
  const std::vector<std::string>& metrics() const { return metrics_; }
  double quantile() const;
  bool combined() const { return combined_ != nullptr; }
  // Metric i's decision function (its bands and thresholds).
  const DecisionFunction& function(std::size_t i) const;
  // The combination; precondition: combined().
  const CombinedDecisionFunction& combination() const { return *combined_; }

 private:
  std::shared_ptr<const DecisionFunction> single_;
  std::shared_ptr<const CombinedDecisionFunction> combined_;
  std::vector<std::string> metrics_;
};

struct InspectionOptions {
  int width = 256;  // model resolution (the bands' data.resolution)
  int height = 144;
  PairTiming timing;  // fps of the source and data.skip: every skip-th frame is kept
};

// Where one frame pair's time went, milliseconds of wall clock (docs/runtime.md, "Latency by
// stage"): resizing and converting the frame, the tokenizer's encode, each world model's scoring,
// and the running decision.
struct PairStageTimes {
  double prepare = 0, encode = 0;
  PerClass<double> score;  // class c's world model
  double decide = 0;
};

// The state after one frame pair.
struct InspectionUpdate {
  std::int64_t pair = 0;   // pair index t (kept frames t, t+1)
  std::int64_t frame = 0;  // source frame that completed the pair, PairTiming::frame_of_pair
  double seconds = 0.0;    // PairTiming::seconds_of_pair
  // This pair's score under each class's model, in its band's units (standardised by the band's
  // profile for a functional band, averaged over the band window, calibration/bands.h), as the
  // running maxima are. A
  // combination's is its evidence so far against the class, −ln p_c (as its decision's score).
  PerClass<double> scores;
  // Each metric's score of this pair, in its band's units, in Decider::metrics() order.
  std::vector<std::pair<std::string, PerClass<double>>> metric_scores;
  VideoDecision decision;  // over the pairs so far (running maxima, thresholds, p-values)
  // "pending" while no detector is outside its band; then the class of the pairs so far, updated
  // as the second detector fires ("failure" can become "ood"; under the band statistic `last`
  // the state follows the current values, back to "pending" too). finish() gives the (0,0)
  // reading when neither is outside at the end.
  std::string state;
  std::optional<Action> action;  // set once the state is not pending
  PairStageTimes stages;         // of this pair (zero from finish())
};

class InspectionEngine {
 public:
  // Each class's scorer must score every metric of `decider`; they and the tokenizer are shared,
  // read-only. The first model class's scorer builds each pair's batch (latent_std window).
  InspectionEngine(std::shared_ptr<Tokenizer> tokenizer,
                   PerClass<std::shared_ptr<const PairScorer>> scorers, Decider decider,
                   InspectionOptions options);

  // One source frame (8-bit BGR, any size; DataError otherwise). Frames that data.skip drops
  // and the very first kept frame return nothing; every other kept frame completes a pair.
  std::optional<InspectionUpdate> push(const cv::Mat& frame);

  // A gap in the source (a stream that dropped out and was reconnected): the kept frames and
  // latents are dropped, so the next frame is kept and begins a new pair as the first frame did
  // and no pair spans the gap. The running decision (maxima, firings) and the pair count go on.
  void restart_pairs();

  // The end of the stream: the decision over every pair, with the (0,0) rule applied when
  // neither detector fired. DataError when fewer than two frames were kept.
  InspectionUpdate finish() const;

  const Decider& decider() const { return decider_; }

 private:
  struct Kept;  // the kept frames and latents the next pair needs
  const VideoDecision& current() const;
  bool decided() const;
  InspectionUpdate update() const;

  std::shared_ptr<Tokenizer> tokenizer_;
  PerClass<std::shared_ptr<const PairScorer>> scorers_;
  Decider decider_;
  InspectionOptions options_;
  std::unique_ptr<RunningDecision> running_;              // one metric
  std::unique_ptr<RunningCombination> running_combined_;  // or a combination
  std::shared_ptr<Kept> kept_;
  std::int64_t frames_seen_ = 0;
  std::int64_t skip_origin_ = 0;  // frames_seen_ at the last restart: data.skip counts from it
  std::int64_t pairs_ = 0;
  PerClass<double> last_scores_;
  std::vector<std::pair<std::string, PerClass<double>>> last_metric_scores_;
};

// State names: "pending" | "success" | "failure" | "ood".
const char* live_state_name(const std::optional<VideoClass>& decided);

}  // namespace wmfc

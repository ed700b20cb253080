// The hybrid decision (DESIGN §4 "Decision", paper Eq. 1–3): two conformal detectors
//   D_s = ℓ_s > η_s (success model, success calibration band)
//   D_f = ℓ_f > η_f (failure model, failure calibration band)
// with η under the bands' decision rule (default the paper's empirical quantile, conformal.h);
// the finite-sample conformal η is carried beside it for the coverage table. With a two-sided
// test (calibration.test) a detector also fires when the running minimum of its scores falls
// below a lower threshold η_lo, and the p-values are two-sided (conformal.h).
// on the running maximum of each model's per-pair scores, combined as
//   (D_s, D_f) = (0,1) → success, (1,0) → known failure, (1,1) → OOD,
//   (0,0) → the class whose model gives the larger conformal p-value (tie → success); counted.
// Detection time k̂ = the first pair at which either detector fires.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calibration/bands.h"
#include "calibration/conformal.h"
#include "core/manifest.h"

namespace wmfc {

// When a video's class is read. kAtDetection is DESIGN §4: at k̂, or at the end when neither
// detector fires. At k̂ usually only one detector has fired, so OOD needs both to fire on the
// same pair; kAtEnd reads both detectors on the whole trajectory (the trajectory-level decision
// behind the paper's accuracy tables, where OOD (Total) <= min(OOD (Succ), OOD (Fail))).
enum class ClassReadout { kAtDetection, kAtEnd };
const char* to_string(ClassReadout readout);  // "detection" | "end"
std::optional<ClassReadout> parse_class_readout(const std::string& text);

// Time of a frame pair. Pair t joins kept frames t and t+1, i.e. source frames t·skip and
// (t+1)·skip; it is scored when source frame (t+1)·skip arrives, at (t+1)·skip / fps seconds.
struct PairTiming {
  double fps = 0.0;       // frames per second of the recorded video (the manifest's fps), > 0
  std::int64_t skip = 1;  // data.skip, >= 1

  std::int64_t frame_of_pair(std::int64_t t) const { return (t + 1) * skip; }
  double seconds_of_pair(std::int64_t t) const;
};

// The firing rule of one detector, the only statement of it: the trajectory has left the band
// when the maximum of its scores is above η or (two-sided) their minimum is below η_lo (−inf for a
// one-sided test, which never fires). NaN never leaves: a minimum that was not recorded.
inline bool leaves_band(double max_score, double min_score, double eta, double eta_low) {
  return max_score > eta || min_score < eta_low;
}

// The four-way rule on one pair of detector outputs; `undecided` (optional) reports (0,0).
VideoClass combine_detectors(bool d_success, bool d_failure, double p_success, double p_failure,
                             bool* undecided = nullptr);

// Live-monitor action for a class (paper §V): success → proceed to the next gauge, known failure
// → record the gauge and revisit it later, OOD → zoom and process new frames.
enum class Action { kProceed, kRevisitLater, kZoomAndRetry };
Action action_for(VideoClass decision);
const char* to_string(Action action);  // "proceed" | "revisit_later" | "zoom_and_retry"

// One detector's first firing on the running maximum.
struct Firing {
  std::int64_t pair = -1;   // first pair with running max > η (or running min < η_lo); -1 = never
  std::int64_t frame = -1;  // PairTiming::frame_of_pair, -1 = never
  double seconds = 0.0;     // PairTiming::seconds_of_pair; NaN = never
  bool fired() const { return pair >= 0; }
};

struct VideoDecision {
  std::string metric;
  double quantile = 0.0;
  QuantileMethod method = QuantileMethod::kEmpirical;  // rule of eta_success, eta_failure
  ScoreTest test = ScoreTest::kOneSided;
  std::int64_t pairs = 0;
  ConformalThreshold eta_success, eta_failure;  // the detectors' thresholds (rule `method`)
  // Two-sided: the detectors' lower thresholds; one-sided: −inf.
  ConformalThreshold eta_low_success, eta_low_failure;
  // The conformal-rule thresholds ⌈(n+1)q⌉ at the same level, for the coverage table; equal to
  // eta_* when method is kConformal.
  ConformalThreshold conformal_success, conformal_failure;
  ConformalThreshold conformal_low_success, conformal_low_failure;
  std::int64_t n_success = 0, n_failure = 0;    // calibration trajectories per band
  double score_success = 0, score_failure = 0;  // trajectory scores ℓ_s, ℓ_f (max over pairs)
  double min_success = 0, min_failure = 0;      // minima over the pairs (the lower tail)
  double p_success = 0, p_failure = 0;          // conformal p-values (two-sided: both tails)
  Firing success, failure;                      // each detector's first firing
  Firing detection;                             // k̂: the earlier of the two (ties: same pair)
  VideoClass at_detection = VideoClass::kSuccess;  // class read at k̂ (at the end if none fired)
  VideoClass at_end = VideoClass::kSuccess;        // class from the whole trajectory
  bool undecided = false;                          // (0,0): neither fired, resolved by p-values

  VideoClass decision(ClassReadout readout) const {
    return readout == ClassReadout::kAtDetection ? at_detection : at_end;
  }
};

// The full decision function of one metric at one quantile. Thresholds are computed once here
// (with the +inf warning, if any, logged once).
class DecisionFunction {
 public:
  DecisionFunction(MetricBand success, MetricBand failure, double quantile);

  // Per-pair scores of one video from the success and the failure model (same pairs, same
  // length >= 1, no NaN; DataError otherwise).
  VideoDecision decide(const std::vector<double>& pair_scores_success,
                       const std::vector<double>& pair_scores_failure,
                       const PairTiming& timing) const;

  const ConformalThreshold& eta_success() const { return eta_success_; }
  const ConformalThreshold& eta_failure() const { return eta_failure_; }
  const ConformalThreshold& conformal_success() const { return conformal_success_; }
  const ConformalThreshold& conformal_failure() const { return conformal_failure_; }
  const ConformalThreshold& eta_low_success() const { return eta_low_success_; }
  const ConformalThreshold& eta_low_failure() const { return eta_low_failure_; }
  const ConformalThreshold& conformal_low_success() const { return conformal_low_success_; }
  const ConformalThreshold& conformal_low_failure() const { return conformal_low_failure_; }
  ScoreTest test() const { return success_.test; }
  double quantile() const { return quantile_; }
  const std::string& metric() const { return success_.metric; }
  const MetricBand& success_band() const { return success_; }
  const MetricBand& failure_band() const { return failure_; }

 private:
  MetricBand success_;
  MetricBand failure_;
  double quantile_;
  ConformalThreshold eta_success_;
  ConformalThreshold eta_failure_;
  ConformalThreshold conformal_success_;
  ConformalThreshold conformal_failure_;
  ConformalThreshold eta_low_success_;
  ConformalThreshold eta_low_failure_;
  ConformalThreshold conformal_low_success_;
  ConformalThreshold conformal_low_failure_;
};

// The same decision, one frame pair at a time (live monitoring): after pushing the pairs of a
// video, current() equals DecisionFunction::decide on them — decide is implemented this way.
// Before either detector fires, current().at_detection is the provisional (0,0) reading.
class RunningDecision {
 public:
  // `function` must outlive this object.
  RunningDecision(const DecisionFunction& function, const PairTiming& timing);

  // The next pair's scores from the success and the failure model; DataError when one is NaN.
  void push(double score_success, double score_failure);
  // The decision over the pairs pushed so far (pairs = 0: nothing pushed yet).
  const VideoDecision& current() const { return d_; }
  // Whether a detector has fired, i.e. k̂ is known.
  bool decided() const { return d_.detection.fired(); }

 private:
  const DecisionFunction* function_;
  PairTiming timing_;
  VideoDecision d_;
};

}  // namespace wmfc

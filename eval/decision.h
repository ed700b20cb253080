// The hybrid decision (DESIGN §4 "Decision", paper Eq. 1–3): one conformal detector per model
// class c (core/classes.h; success and failure today), D_c = ℓ_c > η_c (c's model, c's
// calibration band), on the running maximum of c's model's per-pair scores, with η under the
// bands' decision rule (default the paper's empirical quantile, conformal.h); the finite-sample
// conformal η is carried beside it for the coverage table. With a two-sided test
// (calibration.test) a detector also fires when the running minimum of its scores falls below a
// lower threshold η_lo, and the p-values are two-sided (conformal.h). The detectors combine as
//   (D_s, D_f) = (0,1) → success, (1,0) → known failure, (1,1) → OOD,
//   (0,0) → the class whose model gives the larger conformal p-value (tie → success), or one
//   class named beforehand (eval.undecided: a cautious reading, e.g. failure); counted.
// With a functional band (calibration/bands.h) each score s_t is first standardised by the band's
// profile, z_t = (s_t − μ_t)/σ_t, and with a band window w > 1 averaged over the last w pairs
// (MetricBand::banded); the statistics above are those of the banded values. Under the band
// statistic `last` (calibration.band_statistic) ℓ_c and the minimum are the current pair's banded
// value instead of the running extremes: a detector is outside its band while that value is, and
// the class at the end is read from the last pair's.
// Detection time k̂ = the first pair at which any detector fires. Everything per class is held
// in a PerClass, indexed by VideoClass.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calibration/bands.h"
#include "calibration/conformal.h"
#include "core/classes.h"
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

// The four-way rule on the detectors of one trajectory, as the general decision (DESIGN §4) with
// one score: the prediction set Γ is the classes whose detector has not fired; Γ empty → OOD,
// one class → that class, several → `undecided_as` when it is one of them, else the class of
// the largest conformal p-value (a tie → the earlier in kModelClasses, success), reported in
// `undecided` (optional). With success and failure this is the four-way rule above.
VideoClass combine_detectors(const PerClass<bool>& fired, const PerClass<double>& p,
                             bool* undecided = nullptr,
                             std::optional<VideoClass> undecided_as = std::nullopt);
// How a (0,0) video is read, in words for the reports: "labelled by the larger conformal
// p-value" for nullopt (the default), else "read as <class> (eval.undecided)".
std::string undecided_wording(const std::optional<VideoClass>& undecided_as);

// Live-monitor action for a class (paper §V): success → proceed to the next gauge, known failure
// → record the gauge and revisit it later, OOD → zoom and process new frames.
enum class Action { kProceed, kRevisitLater, kZoomAndRetry };
Action action_for(VideoClass decision);
const char* to_string(Action action);  // "proceed" | "revisit_later" | "zoom_and_retry"

// One detector's firing: the first pair of its run outside the band that reaches the last pair
// decided. Under the extremes statistic the first pair with running max > η (or running min <
// η_lo), the first passage; under `last` the first pair from which the current value stays
// outside, so a video that ends inside the band has none.
struct Firing {
  std::int64_t pair = -1;   // that pair; -1 = never (or not outside now)
  std::int64_t frame = -1;  // PairTiming::frame_of_pair, -1 = never
  double seconds = 0.0;     // PairTiming::seconds_of_pair; NaN = never
  bool fired() const { return pair >= 0; }
};

// One class's thresholds at one quantile, from its band.
struct ClassThresholds {
  ConformalThreshold eta;      // the detector's threshold η_c under the bands' rule (`method`)
  ConformalThreshold eta_low;  // two-sided: the lower threshold η_lo; one-sided: −inf
  // The conformal-rule thresholds ⌈(n+1)q⌉ at the same level, for the coverage table; equal to
  // eta, eta_low when the rule is the conformal one.
  ConformalThreshold eta_conformal;
  ConformalThreshold eta_conformal_low;
};

// One class's side of a video's decision: its thresholds, its model's trajectory statistics and
// its detector.
struct ClassDecision : ClassThresholds {
  std::int64_t n = 0;  // calibration trajectories of the band
  double score = 0;    // trajectory score ℓ_c: the maximum over the pairs
  double min = 0;      // the minimum over the pairs (the lower tail)
  double p = 0;        // conformal p-value p_c of the trajectory (two-sided: both tails)
  Firing firing;       // the detector's first firing
};

struct VideoDecision {
  std::string metric;
  double quantile = 0.0;
  QuantileMethod method = QuantileMethod::kEmpirical;  // rule of each class's eta
  ScoreTest test = ScoreTest::kOneSided;
  std::int64_t pairs = 0;
  PerClass<ClassDecision> classes;
  Firing detection;                                // k̂: the earliest firing (ties: same pair)
  VideoClass at_detection = VideoClass::kSuccess;  // class read at k̂ (at the end if none fired)
  VideoClass at_end = VideoClass::kSuccess;        // class from the whole trajectory
  bool undecided = false;                          // inside every band (0,0)
  // How a video inside every band is read: nullopt, by the larger p-value; else that class.
  std::optional<VideoClass> undecided_as;

  VideoClass decision(ClassReadout readout) const {
    return readout == ClassReadout::kAtDetection ? at_detection : at_end;
  }
};

// One step of a running decision, after pair t's running statistics (score, min) and p-value
// are set in d.classes: records each detector's firing (leaves_band with its η: the start of its
// run outside the band), the class from the whole trajectory and k̂, the earliest firing, with
// the class read there. The one
// statement of that rule for RunningDecision and RunningCombination (eval/combination.h).
void advance_detectors(VideoDecision& d, std::int64_t t, const PairTiming& timing);

// The full decision function of one metric at one quantile. Thresholds are computed once here
// (with the +inf warning, if any, logged once). RuntimeError when the bands are of different
// metrics, rules or tests.
class DecisionFunction {
 public:
  DecisionFunction(PerClass<MetricBand> bands, double quantile);

  // Per-pair scores of one video from each class's model (same pairs, same length >= 1, no NaN;
  // DataError otherwise).
  VideoDecision decide(const PerClass<std::vector<double>>& pair_scores,
                       const PairTiming& timing) const;

  const ClassThresholds& thresholds(VideoClass c) const { return thresholds_[c]; }
  const MetricBand& band(VideoClass c) const { return bands_[c]; }
  ScoreTest test() const { return bands_[kModelClasses.front()].test; }
  QuantileMethod method() const { return bands_[kModelClasses.front()].method; }
  double quantile() const { return quantile_; }
  const std::string& metric() const { return bands_[kModelClasses.front()].metric; }
  // How a video inside both bands is read (eval.undecided; default nullopt: the larger p-value).
  const std::optional<VideoClass>& undecided_as() const { return undecided_as_; }
  void set_undecided_as(std::optional<VideoClass> c) { undecided_as_ = c; }

 private:
  PerClass<MetricBand> bands_;
  double quantile_;
  PerClass<ClassThresholds> thresholds_;
  std::optional<VideoClass> undecided_as_;
};

// The same decision, one frame pair at a time (live monitoring): after pushing the pairs of a
// video, current() equals DecisionFunction::decide on them — decide is implemented this way.
// Before either detector fires, current().at_detection is the provisional (0,0) reading.
class RunningDecision {
 public:
  // `function` must outlive this object.
  RunningDecision(const DecisionFunction& function, const PairTiming& timing);

  // The next pair's score from each class's model; DataError when one is NaN.
  void push(const PerClass<double>& scores);
  // The decision over the pairs pushed so far (pairs = 0: nothing pushed yet).
  const VideoDecision& current() const { return d_; }
  // Whether a detector has fired, i.e. k̂ is known.
  bool decided() const { return d_.detection.fired(); }
  // The last pair's values in each class's band units (MetricBand::banded), which the running
  // maximum and minimum take; 0 before the first push.
  const PerClass<double>& banded() const { return last_; }

 private:
  const DecisionFunction* function_;
  PairTiming timing_;
  VideoDecision d_;
  PerClass<BandedScores> banded_;
  PerClass<double> last_;
};

}  // namespace wmfc

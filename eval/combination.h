// A detector of several scores: one decision for any number of them. Per model class c and
// frame pair t, each score's conformal p-value under c's band (the running maximum, and minimum
// when two-sided, as DecisionFunction computes it) is combined by a rule valid under dependence
// (PValueCombination, calibration/conformal.h) into p_c(t). Class c's detector fires at the first
// pair where p_c ≤ α_c, and the prediction set is Γ = {c : p_c > α_c}: Γ empty → OOD, one class →
// that class, several → undecided, read as the class of the largest p_c (combine_detectors,
// eval/decision.h). Under the extremes band statistic the running p-values never rise, so the
// firing is a first passage; under `last` (calibration.band_statistic) they are those of the
// current pair's values, and Γ at the end is that of the last pair.
//
// α_c is the level the bands' rule gives one score: with n_c calibration trajectories and the
// threshold's rank k_c (threshold_rank, conformal.h), α_c = (n_c − k_c + 1)/(n_c + 1), so that a
// single score's p-value is ≤ α_c exactly when its maximum is above η_c = s_(k_c). With one score
// the combination is therefore the paper's detector under the same rule; under the conformal rule
// α_c = ⌊(n_c + 1)(1 − q)⌋/(n_c + 1) ≤ 1 − q, the usual conformal prediction set.
//
// The min-P rule ("minp(reader+latent_pred_error)") calibrates the combination itself. Among the
// n_c + 1 trajectories, class c's calibration videos and the one being decided, each score's
// p-value of each trajectory is its rank among all n_c + 1 (of the maximum; two-sided, of the
// nearer tail), T is a trajectory's smallest p-value over the scores, ties broken by the next
// smallest and so on, and p_c = #{T_j ≤ T_video}/(n_c + 1): a conformal p-value of T, valid when
// the n_c + 1 trajectories are exchangeable (exact but for ties of every p-value), as small as
// 1/(n_c + 1) whatever the number of scores, where Bonferroni's can fall no lower than
// m/(n_c + 1) (2m/(n_c + 1) two-sided). Every score of a min-P combination needs bands of the
// same calibration videos (RuntimeError naming the scores otherwise). As the video's running
// maxima rise (and minima fall) its p-values fall and the others' rise, so p_c never rises
// either. With one one-sided score, p_c is that score's p-value.
//
// A combination is named by its key, which the config (eval.combinations, eval.detector) and the
// tables use: "bonferroni(frame_stats+latent_pred_error)". Its rows of per_video.csv hold, per
// class, score = −ln p_c (the evidence against c at the end of the trajectory), eta = −ln α′_c
// with α′_c = α_c (1 + 1e-9) (the rows' rule score > eta is then p_c ≤ α_c, free of rounding
// noise at equality; +inf when α_c = 0), the same for the conformal rule's eta, min = NaN and
// p = p_c. One-sided and two-sided bands alike: each score's p-value is its band's.
#pragma once

#include <string>
#include <vector>

#include "calibration/conformal.h"
#include "eval/decision.h"

namespace wmfc {

struct Combination {
  PValueCombination rule = PValueCombination::kBonferroni;
  std::vector<std::string> metrics;  // score keys (scores.h), distinct, at least one

  std::string key() const;  // "bonferroni(frame_stats+latent_pred_error)"
};

// Whether `text` is a combination's key rather than a metric's (it has a parenthesis).
bool is_combination_key(const std::string& text);
// "rule(metric+metric+…)", spaces allowed → Combination. ConfigError naming `text` and what is
// wrong: not of that shape, an unknown rule, an unknown or repeated metric.
Combination parse_combination(const std::string& text);

// The combined decision of one combination at one quantile.
class CombinedDecisionFunction {
 public:
  // `functions`: one per metric of `combination`, in its order, all at the same quantile, under
  // the same rule and test and with the same reading of (0,0) (RuntimeError otherwise).
  CombinedDecisionFunction(Combination combination, std::vector<DecisionFunction> functions);

  // pair_scores[i]: the per-pair scores of metric i from each class's model (as
  // DecisionFunction::decide takes them; every metric the same number of pairs, DataError
  // otherwise).
  VideoDecision decide(const std::vector<PerClass<std::vector<double>>>& pair_scores,
                       const PairTiming& timing) const;

  // Why a class's detector can never fire, one line per such class (empty when both can): the
  // smallest p-value any video can get, every metric's smallest (1/(n+1) one-sided, 2/(n+1)
  // two-sided) combined by the rule (min-P: 1/(n+1)), is above the class's level α_c. At q = 0.9
  // the Bonferroni combination of two two-sided scores needs n >= 30 calibration videos to fire
  // at all, and then only on a video beyond every calibration trajectory on one tail of one score.
  std::vector<std::string> silent_detector_notes() const;

  // The min-P rule's p_c of a video whose running maxima and minima (in each band's units, one
  // per metric in the combination's order) are `maxima` and `minima` (header). Precondition:
  // the rule is kMinP.
  double min_p_value(VideoClass c, const std::vector<double>& maxima,
                     const std::vector<double>& minima) const;

  const Combination& combination() const { return combination_; }
  const std::string& key() const { return key_; }
  const std::vector<DecisionFunction>& functions() const { return functions_; }
  double quantile() const { return functions_.front().quantile(); }
  // How a video inside both bands is read: its functions' (DecisionFunction::undecided_as).
  const std::optional<VideoClass>& undecided_as() const {
    return functions_.front().undecided_as();
  }

 private:
  // The min-P rule's calibration trajectories of one class: per metric, each calibration video's
  // maximum and minimum, the videos in one order for every metric, and how many calibration
  // maxima are at least its maximum (minima at most its minimum), its own included.
  struct JointCalibration {
    std::vector<std::vector<double>> maxima, minima;           // [metric][video]
    std::vector<std::vector<std::int64_t>> at_least, at_most;  // [metric][video]
  };

  Combination combination_;
  std::string key_;
  std::vector<DecisionFunction> functions_;
  PerClass<JointCalibration> joint_;  // kMinP only
};

// The same decision one pair at a time; after pushing a video's pairs current() equals
// CombinedDecisionFunction::decide on them (decide is implemented this way).
class RunningCombination {
 public:
  // `function` must outlive this object.
  RunningCombination(const CombinedDecisionFunction& function, const PairTiming& timing);

  // The next pair's score of each metric (in the combination's order) from each class's model;
  // DataError when the count is wrong or a score is NaN.
  void push(const std::vector<PerClass<double>>& scores);
  const VideoDecision& current() const { return d_; }
  bool decided() const { return d_.detection.fired(); }
  // The running decision of the combination's i-th metric alone.
  const RunningDecision& metric(std::size_t i) const { return metrics_.at(i); }

 private:
  const CombinedDecisionFunction* function_;
  PairTiming timing_;
  std::vector<RunningDecision> metrics_;
  VideoDecision d_;
};

}  // namespace wmfc

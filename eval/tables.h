// The evaluation tables (DESIGN §4 "Tables"), computed from per-video results alone, so that
// `per_video.csv` regenerates every table:
//   accuracy        per quantile: OOD (Succ), OOD (Fail), OOD (Total), Fail (Total), Succ (Total)
//   detection time  at one quantile: mean ± standard error of k̂ − k_human (seconds)
//   AUROC           per metric and model, on the trajectory scores
//   coverage        per class, against the conformal band [q, q + 1/(n+1)]
//   thresholds      per metric, model and quantile: η under the decision rule and the conformal η
// plus the count of (0,0) decisions. Accuracy and detection times use the rows' decision rule
// (`method`, default the paper's empirical quantile); coverage always uses the conformal η.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/classes.h"
#include "core/manifest.h"
#include "eval/decision.h"

namespace wmfc {

// One class's columns of a per_video.csv row: its side of the video's decision (ClassDecision,
// eval/decision.h, with the same names), as numbers.
struct ClassRow {
  std::int64_t n = 0;      // calibration trajectories of the band
  double eta = 0.0;        // the detector's threshold; may be +inf
  double eta_low = -kInf;  // two-sided lower threshold; −inf one-sided
  // Conformal-rule thresholds (coverage table); may be ±inf. NaN = not recorded (a version-1
  // file whose method was empirical).
  double eta_conformal = 0.0;
  double eta_conformal_low = -kInf;
  double score = 0.0;  // trajectory maximum
  double min = kNaN;   // trajectory minimum; NaN = not recorded
  double p = 0.0;      // conformal p-value
  // First firing of the detector, seconds (ClassDecision::firing.seconds); NaN = never.
  double fired_s = 0.0;

 private:
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

// One row of per_video.csv: one test video × metric × quantile (format in docs/calibration.md).
struct PerVideoRow {
  std::string id;
  VideoClass video_class = VideoClass::kSuccess;  // ground truth
  std::string scenario;
  double fps = 0.0;
  double onset_s = 0.0;  // k_human: when a human observer can tell the class
  std::string metric;
  double quantile = 0.0;
  QuantileMethod method = QuantileMethod::kEmpirical;  // rule of each class's eta
  ScoreTest test = ScoreTest::kOneSided;
  std::int64_t pairs = 0;
  double k_hat_s = 0.0;  // NaN = no detector fired
  std::int64_t k_hat_frame = -1;
  VideoClass decision_at_detection = VideoClass::kSuccess;
  VideoClass decision_at_end = VideoClass::kSuccess;
  bool undecided = false;  // inside every band (0,0), resolved by p-values
  PerClass<ClassRow> classes;

  VideoClass decision(ClassReadout readout) const {
    return readout == ClassReadout::kAtDetection ? decision_at_detection : decision_at_end;
  }
  // D_c: leaves_band (decision.h) with class c's values.
  bool fired(VideoClass c) const;
};

PerVideoRow per_video_row(const ManifestEntry& video, const VideoDecision& decision);

// hits / total as a percentage; NaN when total = 0.
struct Rate {
  std::int64_t hits = 0;
  std::int64_t total = 0;
  double percent() const;
};

// The paper's columns OOD (Succ), OOD (Fail), OOD (Total), Fail (Total), Succ (Total).
struct AccuracyRow {
  std::string metric;
  PerClass<Rate> ood_by;       // OOD (Succ), OOD (Fail): OOD videos on which c's detector fired
  Rate ood_total;              // OOD (Total): OOD videos classified OOD
  PerClass<Rate> class_total;  // Fail (Total), Succ (Total): c's videos classified c
  std::int64_t undecided = 0;  // (0,0) decisions over all test videos
  std::int64_t videos = 0;
};

struct AccuracyTable {
  double quantile = 0.0;
  std::vector<AccuracyRow> rows;
};

// Mean ± standard error (sample std with n−1, over √n) of k̂ − k_human over the videos where
// the detector fired; se is NaN for count < 2, mean NaN for count 0.
struct MeanSe {
  double mean = 0.0;
  double se = 0.0;
  std::int64_t count = 0;  // videos where the detector fired
  std::int64_t total = 0;  // videos of that class
};
MeanSe mean_and_standard_error(const std::vector<double>& values, std::int64_t total);

// The paper's columns OOD (Succ), OOD (Fail), Success (Fail), Failure (Succ).
struct DetectionRow {
  std::string metric;
  PerClass<MeanSe> ood_by;    // OOD videos, c's detector
  PerClass<MeanSe> other_by;  // the other model classes' videos, c's detector
};

struct DetectionTable {
  double quantile = 0.0;
  std::vector<DetectionRow> rows;
};

// Rank-based AUROC (Mann–Whitney U / (n_pos n_neg), tied scores get average ranks), equal to
// sklearn.metrics.roc_auc_score; higher positive scores = better. NaN when a side is empty.
double auroc(const std::vector<double>& negatives, const std::vector<double>& positives);

// Class c's model, c's own test videos as the negative (nominal) class against the positives.
struct ModelAuroc {
  double vs_ood = 0;    // OOD videos
  double vs_other = 0;  // the other model classes' videos
  double vs_rest = 0;   // both
};

struct AurocRow {
  std::string metric;
  PerClass<ModelAuroc> classes;
};

// Share of a model's own-class test videos inside its band (score <= η, and minimum >= η_lo when
// two-sided), and the conformal band that exchangeable data would fall in (in expectation; a
// finite test set scatters around it): [q, q + 1/(n+1)] one-sided; [q, min(1, (1+q)/2 +
// 1/(n+1))] two-sided, where each tail holds α/2 and the two may overlap.
struct CoverageCell {
  std::int64_t covered = 0;
  std::int64_t total = 0;
  std::int64_t n_calibration = 0;
  double band_low = 0.0, band_high = 0.0;
  double coverage() const;  // NaN when total = 0
  bool inside() const;
};

struct CoverageRow {
  std::string metric;
  PerClass<CoverageCell> classes;  // c's test videos, c's model
};

struct CoverageTable {
  double quantile = 0.0;
  std::vector<CoverageRow> rows;
};

// The thresholds of one metric at one quantile, every model, under both rules (lower ones −inf
// for a one-sided test); the same names as ClassRow.
struct ThresholdCell {
  struct Class {
    double eta = 0.0, eta_low = 0.0;                      // decision rule
    double eta_conformal = 0.0, eta_conformal_low = 0.0;  // conformal rule (NaN: not recorded)
  };
  double quantile = 0.0;
  PerClass<Class> classes;
};

struct ThresholdRow {
  std::string metric;
  PerClass<std::int64_t> n;
  std::vector<ThresholdCell> cells;  // one per quantile, ascending
};

struct TableOptions {
  ClassReadout readout = ClassReadout::kAtDetection;
  // Quantile of the detection-time table; unset: 0.95 when evaluated (the paper's), else the
  // lowest quantile present. With a single quantile evaluated the table is at that one.
  std::optional<double> detection_quantile;
  // How the decisions read a video inside both bands (eval.undecided; nullopt: the larger
  // conformal p-value): eval's and the live monitor's decision functions, and the tables' wording.
  std::optional<VideoClass> undecided_as;
};

// The level of the detection-time table among the evaluated `quantiles` (ascending, non-empty):
// options.detection_quantile when it is among them, or whatever it is when only one level is
// evaluated (the table can only be at that one); unset, 0.95 when evaluated, else the lowest.
// nullopt when the configured level is not among two or more evaluated ones.
std::optional<double> detection_quantile(const TableOptions& options,
                                         const std::vector<double>& quantiles);

struct EvalReport {
  ClassReadout readout = ClassReadout::kAtDetection;
  std::optional<VideoClass> undecided_as;              // TableOptions::undecided_as
  QuantileMethod method = QuantileMethod::kEmpirical;  // decision rule of every row
  ScoreTest test = ScoreTest::kOneSided;               // test of every row
  std::vector<double> quantiles;                       // ascending
  std::vector<std::string> metrics;                    // table order
  std::map<VideoClass, std::int64_t> videos = {        // test videos of each class (every class)
      {VideoClass::kSuccess, 0},
      {VideoClass::kFailure, 0},
      {VideoClass::kOod, 0}};
  std::vector<AccuracyTable> accuracy;  // one per quantile
  DetectionTable detection;
  std::vector<AurocRow> auroc;
  std::vector<CoverageTable> coverage;   // one per quantile (conformal thresholds)
  std::vector<ThresholdRow> thresholds;  // one per metric
};

// DataError when rows repeat a (video, metric, quantile), when the (metric, quantile) groups do
// not cover the same videos, when a video's trajectory score differs between quantiles, when rows
// use different decision rules or tests, or when the detection quantile was not evaluated.
EvalReport build_report(const std::vector<PerVideoRow>& rows, const TableOptions& options);

}  // namespace wmfc

// The bands artifact `bands.json` (DESIGN §6): per model (success | failure) × metric the sorted
// calibration trajectory scores, the thresholds at the configured quantiles under both rules (the
// band's decision rule and the finite-sample conformal one the coverage table uses), the latent
// and frame statistics the distance scores use, and the provenance hashes `eval` checks.
//
// Format version 6 adds a band's reference (calibration.band_reference: the calibration videos'
// whole-trajectory statistics, or their statistics up to each pair, kept as their banded
// trajectories; the whole trajectory in older files). Version 5 adds a band's statistic
// (calibration.band_statistic: the extremes of a trajectory or its last value; extremes in older
// files). Version 4 adds a band's window (calibration.band_window: the trailing mean below; 1 in
// older files). Version 3 adds a band's shape: a functional band (calibration.band: functional)
// stores its per-pair profile μ_t, σ_t, and its scores are those of the standardised trajectory
// (below). Version 2 lists both rules per quantile and records each band's test (one- or
// two-sided; two-sided bands add the calibration minima and lower thresholds); version 1 (one
// rule, the band's `method`, one-sided) still reads. Versions 1 and 2 hold constant bands.
//
// Statistics are large (a D×k PCA basis), so each lives in a sibling binary file
// `<stem>.<model>.<name>.stats` (LatentStatistics::save) that bands.json names and hashes;
// the reader refuses a sibling whose hash differs. Layout: docs/calibration.md.
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calibration/conformal.h"
#include "calibration/statistics.h"
#include "core/manifest.h"

namespace wmfc {

constexpr int kBandsFormatVersion = 6;

// The shape of a band over the trajectory. kConstant is the paper's: one threshold η for every
// pair. kFunctional is FAIL-Detect's time-varying band (Xu et al. 2025): per pair t the mean μ_t
// and standard deviation σ_t of the model's scores on its statistics videos (the training split),
// and the band is μ_t + h·σ_t, h the threshold of the standardised trajectory z_t = (s_t − μ_t)/σ_t
// (its maximum over the trajectory against the calibration videos' maxima; two-sided, its
// minimum too, so the lower bound is μ_t − h_lo·σ_t). The approach phase of an inspection, whose
// camera motion makes every model's scores high, then no longer sets one threshold for the whole
// video.
enum class BandShape { kConstant, kFunctional };
const char* to_string(BandShape shape);  // "constant" | "functional"
std::optional<BandShape> parse_band_shape(const std::string& text);

// What a band holds of a trajectory. kExtremes is the paper's: the maximum of its banded values
// (two-sided: and their minimum); the detector compares the running maximum (minimum), so it
// fires at a first passage and stays fired. kLast is the state the trajectory ends in: its last
// banded value (with a band window w, the mean of its last w pairs), the maximum and the minimum
// being that one value; the detector compares the value of the current pair, so it fires while
// the state is outside the band, and the class at the end is read from the last value alone. A
// class that is defined by how an inspection ends (docs/simulator.md) is tested on that end, and
// a failure whose gauge could still be read before its onset is no longer one "read at some
// time", as its extremes make it.
enum class BandStatistic { kExtremes, kLast };
const char* to_string(BandStatistic statistic);  // "extremes" | "last"
std::optional<BandStatistic> parse_band_statistic(const std::string& text);

// What a pair's statistic is compared with. kTrajectory is the paper's: the calibration videos'
// statistics of their whole trajectories (their extremes, or their last values), one set of
// thresholds for every pair. kPair compares pair t with the calibration videos' statistics of
// their first t+1 pairs (under `last`, their banded values at pair t; under `extremes`, their
// running extremes to pair t), a conformal band per pair: at a video's last pair, the whole
// trajectory's when the calibration videos are as long; a calibration video shorter than t+1
// pairs counts with its whole trajectory. A video is then compared, at every moment, with where
// the calibration videos of its class stood at the same moment of their inspection.
enum class BandReference { kTrajectory, kPair };
const char* to_string(BandReference reference);  // "trajectory" | "pair"
std::optional<BandReference> parse_band_reference(const std::string& text);

// μ_t and σ_t of a functional band. Pairs past the profile's end take its last value (a video
// longer than every statistics video).
struct BandProfile {
  std::vector<double> mean;  // μ_t
  std::vector<double> sd;    // σ_t > 0, floored (fit_band_profile)
  std::int64_t videos = 0;   // statistics trajectories it was fitted on

  bool empty() const { return mean.empty(); }
  // (s − μ_t)/σ_t; the identity for an empty profile (a constant band).
  double standardize(std::int64_t t, double score) const;
  // The standardised trajectory of per-pair scores s_0 … s_{T-1}.
  std::vector<double> standardized(const std::vector<double>& pair_scores) const;
  // μ_t + z·σ_t: a standardised value (a threshold h) in the score's own units at pair t.
  double unstandardize(std::int64_t t, double z) const;
};

// The profile of per-pair score trajectories (one per statistics video, any lengths >= 1): μ_t
// and the sample standard deviation σ_t over the trajectories that reach pair t, up to the last
// pair that at least 2 reach. σ_t is floored at kProfileSdFloor times the median σ over the pairs
// (and at 1e-12), so a pair on which the training trajectories happen to agree does not divide
// by almost 0. DataError naming `what` with fewer than 2 trajectories or a non-finite score.
constexpr double kProfileSdFloor = 0.1;
// The DataError of fit_band_profile for fewer than 2 trajectories, before any is scored.
void check_profile_videos(std::size_t videos, const std::string& what);
BandProfile fit_band_profile(const std::vector<std::vector<double>>& trajectories,
                             const std::string& what);

// One model's calibration band for one metric.
struct MetricBand {
  std::string metric;  // score key, e.g. "latent_pred_error"
  // Rule of the decision thresholds (accuracy and detection-time tables, monitor, serve).
  QuantileMethod method = QuantileMethod::kEmpirical;
  ScoreTest test = ScoreTest::kOneSided;
  std::vector<double> scores;       // per-trajectory maxima (the paper's scores), ascending, finite
  std::vector<std::string> videos;  // calibration video ids, parallel to `scores`
  // Two-sided only (empty otherwise): the per-trajectory minima, ascending, and their videos.
  std::vector<double> minima;
  std::vector<std::string> minima_videos;
  // Functional bands only (empty: constant): the per-pair profile; `scores` and `minima` are then
  // those of the standardised trajectories.
  BandProfile profile;
  // Pairs of the trailing mean (calibration.band_window, >= 1): the value the thresholds apply to
  // at pair t is the mean of the last min(window, t+1) (standardised) scores, so a short
  // spike, such as one unreadable frame, does not leave the band, while a state that lasts
  // does. 1 = the pair's own score (the paper).
  std::int64_t window = 1;
  // calibration.band_statistic: `scores` and `minima` are the calibration trajectories'
  // extremes or their last values, and a trajectory is tested the same way (trajectory()).
  BandStatistic statistic = BandStatistic::kExtremes;
  // calibration.band_reference. Under kPair, `trajectories` holds each calibration video's
  // banded trajectory, parallel to `videos`, and index_pairs() sorts their statistics per pair.
  BandReference reference = BandReference::kTrajectory;
  std::vector<std::vector<double>> trajectories;

  BandShape shape() const {
    return profile.empty() ? BandShape::kConstant : BandShape::kFunctional;
  }
  // The per-pair values this band's thresholds apply to: each score standardised by the profile
  // (functional) or as it is (constant), then the trailing mean over `window` pairs.
  std::vector<double> banded(const std::vector<double>& pair_scores) const;
  // The (maximum, minimum) a trajectory of banded values is tested on under `statistic`: its
  // extremes, or its last value twice. DataError when it is empty or holds a NaN.
  std::pair<double, double> trajectory(const std::vector<double>& banded_scores) const;

  std::int64_t n() const { return static_cast<std::int64_t>(scores.size()); }
  // Upper η at level q (the maxima at tail_level(q, test)) with this band's decision rule (+inf
  // when the conformal rank exceeds n), or under `rule` whatever the band's method (the coverage
  // table: kConformal). ConformalThreshold::quantile is q.
  ConformalThreshold threshold(double q) const;
  ConformalThreshold threshold(double q, QuantileMethod rule) const;
  // Lower η at level q: two-sided, the minima's lower threshold at tail_level(q, test) (−inf when
  // the conformal rank exceeds n); one-sided, −inf (rank 0).
  ConformalThreshold lower_threshold(double q) const;
  ConformalThreshold lower_threshold(double q, QuantileMethod rule) const;
  // Conformal p-value of a trajectory with maximum `max_score` and minimum `min_score`:
  // one-sided, conformal_p_value of the maximum (`min_score` unused); two-sided,
  // two_sided_p_value of the maximum's upper and the minimum's lower p-value.
  double p_value(double max_score, double min_score) const;

  // The same at pair t: under kPair against the calibration videos' statistics of their first
  // t+1 pairs (index_pairs() first), under kTrajectory the functions above.
  ConformalThreshold threshold_at(std::int64_t t, double q, QuantileMethod rule) const;
  ConformalThreshold lower_threshold_at(std::int64_t t, double q, QuantileMethod rule) const;
  double p_value_at(std::int64_t t, double max_score, double min_score) const;
  // Sorts the calibration trajectories' statistics per pair (kPair). DataError when
  // `trajectories` does not hold one non-empty, finite trajectory per video whose whole
  // statistic is that video's score.
  void index_pairs();

 private:
  // Per pair, the calibration videos' statistics of their first t+1 pairs, ascending: maxima
  // and (two-sided) minima; the last entry holds for every later pair.
  std::vector<std::vector<double>> pair_maxima_, pair_minima_;
  const std::vector<double>& maxima_at(std::int64_t t) const;
  const std::vector<double>& minima_at(std::int64_t t) const;
};

// MetricBand::banded one pair at a time (live decisions): push(s_t) returns the banded value of
// pair t, the same double as banded(s_0 … s_t)[t] (banded pushes a trajectory through this
// class). Holds the last `window` standardised scores.
class BandedScores {
 public:
  BandedScores() = default;  // push() needs a band: assign one first
  // `band` must outlive this object.
  explicit BandedScores(const MetricBand& band) : band_(&band) {}
  double push(double score);

 private:
  const MetricBand* band_ = nullptr;
  std::int64_t t_ = 0;
  std::deque<double> recent_;
};

// Sorts (video id, trajectory score) pairs by score (then id) into a one-sided band.
MetricBand make_band(std::string metric, std::vector<std::pair<std::string, double>> video_scores,
                     QuantileMethod method);
// A two-sided band: the trajectory maxima and minima of the same videos.
MetricBand make_two_sided_band(std::string metric,
                               std::vector<std::pair<std::string, double>> video_maxima,
                               std::vector<std::pair<std::string, double>> video_minima,
                               QuantileMethod method);

struct ModelBands {
  std::string calibration;  // what was scored, e.g. "calib split, class success, 45 videos"
  std::string stats_split;  // split the statistics were fitted on: "train" (default) | "calib"
  std::map<std::string, MetricBand> metrics;           // by metric key
  std::map<std::string, LatentStatistics> statistics;  // "latent", "frame_stats"
};

// Content hashes (core/artifacts.h) of what produced the scores. Empty = not recorded/checked.
struct Provenance {
  std::string config;     // the config sections that determine the scores
  std::string tokenizer;  // Tokenizer::content_hash()
  std::string success_model;
  std::string failure_model;
};

struct Bands {
  std::vector<double> quantiles;  // configured levels; thresholds are stored for these
  Provenance provenance;
  // The resolved experiment (YAML) that produced the bands: `wmfc monitor` and `wmfc serve` load
  // the tokenizer and both models from it. Empty when not recorded.
  std::string experiment;
  // Its paths are relative to this file's folder (Config::resolved_yaml_relative_to), so a run
  // folder can be moved or copied to the robot; false in files that recorded them relative to
  // the working directory of `wmfc calibrate` (key `experiment_paths` absent).
  bool experiment_paths_relative = false;
  ModelBands success;
  ModelBands failure;
  std::filesystem::path file;  // set by read_bands (names the file in errors)

  // model: kSuccess or kFailure. DataError naming the file when the band is missing.
  const ModelBands& model(VideoClass model) const;
  const MetricBand& band(VideoClass model, const std::string& metric) const;
  const LatentStatistics& statistics(VideoClass model, const std::string& name) const;
};

// Writes the statistics siblings, then bands.json, each atomically. Warns above 5 MB in total.
void write_bands(const Bands& bands, const std::filesystem::path& file);

// Reads bands.json and its statistics siblings. DataError naming the file when it is not a bands
// file, is newer than this wmfc reads, lacks a key, holds unsorted scores, thresholds that are not
// the order statistics of its scores, or a sibling whose hash differs from the recorded one.
Bands read_bands(const std::filesystem::path& file);

// An infinite threshold, summarised per cause instead of once per band and level.
struct ThresholdNote {
  // The detectors' own thresholds are +inf (they never fire: worth a warning); false: only the
  // conformal thresholds of the coverage table are (worth an info line).
  bool detectors = false;
  std::string text;
};

// One note per level q (of `quantiles`) at which the conformal rank ⌈(n+1)q⌉ exceeds n for some
// band of `metrics` (empty: every metric), e.g.
//   "q=0.95: the coverage table's conformal thresholds are +inf for 16 of 16 bands (success
//    n=9, failure n=9; a finite one needs n >= 19), so its coverage there is 1 by construction"
// Empty when every threshold is finite.
std::vector<ThresholdNote> infinite_threshold_notes(const Bands& bands,
                                                    const std::vector<std::string>& metrics,
                                                    const std::vector<double>& quantiles);

// Refuses bands produced by another config/tokenizer/model: DataError
//   "<file>: bands were calibrated with a different failure model (failure_model hash <a> in
//    the bands, <b> loaded); run `wmfc calibrate` again"
// listing every differing hash ("; "-separated). Fields left empty in `expected` are not checked.
void check_provenance(const Bands& bands, const Provenance& expected);

}  // namespace wmfc

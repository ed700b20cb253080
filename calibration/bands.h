// The bands artifact `bands.json` (DESIGN §6): per model (success | failure) × metric the sorted
// calibration trajectory scores, the thresholds at the configured quantiles under both rules (the
// band's decision rule and the finite-sample conformal one the coverage table uses), the latent
// and frame statistics the distance scores use, and the provenance hashes `eval` checks.
//
// Format version 2 lists both rules per quantile and records each band's test (one- or
// two-sided; two-sided bands add the calibration minima and lower thresholds); version 1 (one
// rule, the band's `method`, one-sided) still reads.
//
// Statistics are large (a D×k PCA basis), so each lives in a sibling binary file
// `<stem>.<model>.<name>.stats` (LatentStatistics::save) that bands.json names and hashes;
// the reader refuses a sibling whose hash differs. Layout: docs/calibration.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "calibration/conformal.h"
#include "calibration/statistics.h"
#include "core/manifest.h"

namespace wmfc {

constexpr int kBandsFormatVersion = 2;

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

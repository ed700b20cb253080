#include "calibration/bands.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "calibration/scores.h"
#include "core/artifacts.h"
#include "core/errors.h"

namespace wmfc {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kBandsKind = "wmfc-bands";
constexpr std::uintmax_t kSizeBudget = 5u * 1024u * 1024u;  // the paper's "< 5 MB" CP artifacts

const char* model_key(VideoClass model) {
  if (model == VideoClass::kOod)
    throw RuntimeError("bands exist for success and failure models only");
  return to_string(model);
}

// Typed access to the JSON document with errors that name the file and the key path.
class Reader {
 public:
  explicit Reader(fs::path file) : file_(std::move(file)) {}

  const json& at(const json& node, const std::string& key, const std::string& path) const {
    if (!node.is_object() || !node.contains(key))
      fail(path + (path.empty() ? "" : ".") + key, "missing");
    return node.at(key);
  }
  template <typename T>
  T get(const json& node, const std::string& key, const std::string& path) const {
    const json& value = at(node, key, path);
    try {
      return value.get<T>();
    } catch (const json::exception&) {
      fail(path + "." + key, "has the wrong type (" + std::string(value.type_name()) + ")");
    }
  }
  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    throw DataError(file_.string() + ": " + path + ": " + message);
  }
  const fs::path& file() const { return file_; }

 private:
  fs::path file_;
};

json eta_json(const ConformalThreshold& t) {
  return t.infinite() ? json(nullptr) : json(t.eta);
}

// {"quantile": q, "empirical": {"k", "eta"}, "conformal": {"k", "eta"}}: both rules, whichever
// the band decides with (its "method"); two-sided bands add "k_low" and "eta_low" to each.
json threshold_json(const MetricBand& band, double q) {
  json out = {{"quantile", q}};
  for (QuantileMethod rule : {QuantileMethod::kEmpirical, QuantileMethod::kConformal}) {
    const ConformalThreshold upper = band.threshold(q, rule);
    json entry = {{"k", upper.rank}, {"eta", eta_json(upper)}};
    if (band.test == ScoreTest::kTwoSided) {
      const ConformalThreshold lower = band.lower_threshold(q, rule);
      entry["k_low"] = lower.rank;
      entry["eta_low"] = eta_json(lower);
    }
    out[to_string(rule)] = entry;
  }
  return out;
}

// Thresholds are recomputed from the scores; a stored one must agree (hand edits show).
void check_stored_threshold(const Reader& r, const json& entry, const MetricBand& band, double q,
                            QuantileMethod rule, const std::string& path) {
  const auto agrees = [&](const ConformalThreshold& t, const char* k_key, const char* eta_key) {
    const json& eta = r.at(entry, eta_key, path);
    return r.get<std::int64_t>(entry, k_key, path) == t.rank &&
           (t.infinite() ? eta.is_null() : eta.is_number() && eta.get<double>() == t.eta);
  };
  const bool upper = agrees(band.threshold(q, rule), "k", "eta");
  const bool lower = band.test == ScoreTest::kOneSided ||
                     agrees(band.lower_threshold(q, rule), "k_low", "eta_low");
  if (!upper || !lower) {
    r.fail(path, std::string(to_string(rule)) + " threshold at q=" + fmt::format("{}", q) +
                     " is not the order statistic s_(k) of the stored scores");
  }
}

json band_json(const MetricBand& band, const std::vector<double>& quantiles,
               const std::string& model) {
  check_sorted_scores(band.scores, model + "/" + band.metric);
  json thresholds = json::array();
  for (double q : quantiles)
    thresholds.push_back(threshold_json(band, q));
  json out = {{"n", band.n()},
              {"method", to_string(band.method)},
              {"test", to_string(band.test)},
              {"scores", band.scores}};
  if (!band.videos.empty()) out["videos"] = band.videos;
  if (band.test == ScoreTest::kTwoSided) {
    out["minima"] = band.minima;
    if (!band.minima_videos.empty()) out["minima_videos"] = band.minima_videos;
  }
  out["shape"] = to_string(band.shape());
  out["window"] = band.window;
  out["statistic"] = to_string(band.statistic);
  out["reference"] = to_string(band.reference);
  if (band.reference == BandReference::kPair) out["trajectories"] = band.trajectories;
  if (band.shape() == BandShape::kFunctional) {
    out["profile"] = {
        {"videos", band.profile.videos}, {"mean", band.profile.mean}, {"sd", band.profile.sd}};
  }
  out["thresholds"] = thresholds;
  return out;
}

// A functional band's profile: μ and σ of equal length >= 1, finite, σ > 0.
BandProfile profile_from_json(const Reader& r, const json& node, const std::string& path) {
  BandProfile profile;
  profile.videos = r.get<std::int64_t>(node, "videos", path);
  profile.mean = r.get<std::vector<double>>(node, "mean", path);
  profile.sd = r.get<std::vector<double>>(node, "sd", path);
  if (profile.mean.empty() || profile.mean.size() != profile.sd.size()) {
    r.fail(path, fmt::format("mean and sd must hold the same number (>= 1) of pairs, got {} and {}",
                             profile.mean.size(), profile.sd.size()));
  }
  for (std::size_t t = 0; t < profile.mean.size(); ++t) {
    if (!std::isfinite(profile.mean[t]) || !std::isfinite(profile.sd[t]) || !(profile.sd[t] > 0))
      r.fail(path, fmt::format("pair {}: mean {} and sd {} must be finite, sd > 0", t,
                               profile.mean[t], profile.sd[t]));
  }
  return profile;
}

// Sorted, finite scores of the band's n videos (and their ids, when listed).
void check_band_scores(const Reader& r, const std::vector<double>& scores,
                       const std::vector<std::string>& videos, std::int64_t n,
                       const std::string& path, const std::string& key) {
  try {
    check_sorted_scores(scores, key);
  } catch (const DataError& e) {
    r.fail(path, e.what());
  }
  if (static_cast<std::int64_t>(scores.size()) != n) {
    r.fail(path + "." + key,
           "must hold n = " + std::to_string(n) + " values, got " + std::to_string(scores.size()));
  }
  if (!videos.empty() && videos.size() != scores.size()) {
    r.fail(path + "." + (key == "scores" ? "videos" : "minima_videos"),
           "must list one video per score");
  }
}

MetricBand band_from_json(const Reader& r, const json& node, const std::string& metric,
                          const std::string& path, int version,
                          const std::vector<double>& quantiles) {
  MetricBand band;
  band.metric = metric;
  const auto method = parse_quantile_method(r.get<std::string>(node, "method", path));
  if (!method) r.fail(path + ".method", "must be conformal|empirical");
  band.method = *method;
  if (node.contains("test")) {  // version 1: one-sided
    const auto test = parse_score_test(r.get<std::string>(node, "test", path));
    if (!test) r.fail(path + ".test", "must be one_sided|two_sided");
    band.test = *test;
  }
  band.scores = r.get<std::vector<double>>(node, "scores", path);
  if (node.contains("videos")) band.videos = r.get<std::vector<std::string>>(node, "videos", path);
  check_band_scores(r, band.scores, band.videos, band.n(), path, "scores");
  if (version >= 3) {
    const auto shape = parse_band_shape(r.get<std::string>(node, "shape", path));
    if (!shape) r.fail(path + ".shape", "must be constant|functional");
    if (*shape == BandShape::kFunctional)
      band.profile = profile_from_json(r, r.at(node, "profile", path), path + ".profile");
  }
  if (version >= 4) {
    band.window = r.get<std::int64_t>(node, "window", path);
    if (band.window < 1) {
      r.fail(path + ".window",
             "must be a number of pairs >= 1, got " + std::to_string(band.window));
    }
  }
  if (version >= 5) {
    const auto statistic = parse_band_statistic(r.get<std::string>(node, "statistic", path));
    if (!statistic) r.fail(path + ".statistic", "must be extremes|last");
    band.statistic = *statistic;
  }
  if (version >= 6) {
    const auto reference = parse_band_reference(r.get<std::string>(node, "reference", path));
    if (!reference) r.fail(path + ".reference", "must be trajectory|pair");
    band.reference = *reference;
    if (band.reference == BandReference::kPair) {
      band.trajectories = r.get<std::vector<std::vector<double>>>(node, "trajectories", path);
      try {
        band.index_pairs();
      } catch (const DataError& e) {
        r.fail(path + ".trajectories", e.what());
      }
    }
  }
  if (r.get<std::int64_t>(node, "n", path) != band.n()) {
    r.fail(path + ".n", "does not match the number of scores (" + std::to_string(band.n()) + ")");
  }
  if (band.test == ScoreTest::kTwoSided) {
    band.minima = r.get<std::vector<double>>(node, "minima", path);
    if (node.contains("minima_videos"))
      band.minima_videos = r.get<std::vector<std::string>>(node, "minima_videos", path);
    check_band_scores(r, band.minima, band.minima_videos, band.n(), path, "minima");
  }
  const std::string at = path + ".thresholds";
  // The stored thresholds are at the file's quantiles, in order (write_bands writes them so).
  std::vector<double> stored;
  for (const json& t : r.at(node, "thresholds", path))
    stored.push_back(r.get<double>(t, "quantile", at));
  if (stored != quantiles) {
    r.fail(at, fmt::format("thresholds at q = {} but the file's quantiles are {}",
                           fmt::join(stored, ", "), fmt::join(quantiles, ", ")));
  }
  for (const json& t : r.at(node, "thresholds", path)) {
    const auto q = r.get<double>(t, "quantile", at);
    if (version == 1) {  // one rule, the band's method, in the entry itself
      check_stored_threshold(r, t, band, q, band.method, at);
      continue;
    }
    for (QuantileMethod rule : {QuantileMethod::kEmpirical, QuantileMethod::kConformal})
      check_stored_threshold(r, r.at(t, to_string(rule), at), band, q, rule, at);
  }
  return band;
}

// "bands.success.latent." — every statistics file of one bands file, model and statistic starts
// so; the content hash and ".stats" follow.
std::string stats_file_prefix(const fs::path& bands_file, const std::string& model,
                              const std::string& name) {
  return bands_file.stem().string() + "." + model + "." + name + ".";
}

struct StatsFile {
  std::string name;  // "<stem>.<model>.<name>.<content hash>.stats", beside the bands file
  std::string hash;  // its content hash
};

// Saves `stats` beside `bands_file` as "<stem>.<model>.<name>.<content hash>.stats". A
// recalibration therefore never rewrites a file the previous bands.json refers to:
// until the new bands.json replaces it, the previous bands stay whole even when a write fails
// half-way (a full disk).
StatsFile save_stats_file(const LatentStatistics& stats, const fs::path& bands_file,
                          const std::string& model, const std::string& name) {
  const std::string prefix = stats_file_prefix(bands_file, model, name);
  const fs::path folder = bands_file.parent_path();
  const fs::path pending = folder / (prefix + "pending.stats");
  stats.save(pending);
  StatsFile saved;
  saved.hash = hash_file(pending);
  saved.name = prefix + saved.hash + ".stats";
  fs::rename(pending, folder / saved.name);
  return saved;
}

// Removes the statistics files of `bands_file` that `kept` does not list: those of earlier
// calibrations, named as save_stats_file names them or, before content-hashed names, as
// "<stem>.<model>.<name>.stats".
void remove_stale_stats_files(const fs::path& bands_file, const std::set<std::string>& kept) {
  const std::string stem = bands_file.stem().string() + ".";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(bands_file.parent_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(stem, 0) != 0 || entry.path().extension() != ".stats") continue;
    if ((name.rfind(stem + "success.", 0) == 0 || name.rfind(stem + "failure.", 0) == 0) &&
        kept.count(name) == 0) {
      fs::remove(entry.path(), ec);
    }
  }
}

}  // namespace

const char* to_string(BandShape shape) {
  return shape == BandShape::kConstant ? "constant" : "functional";
}

const char* to_string(BandStatistic statistic) {
  return statistic == BandStatistic::kExtremes ? "extremes" : "last";
}

const char* to_string(BandReference reference) {
  return reference == BandReference::kTrajectory ? "trajectory" : "pair";
}

std::optional<BandReference> parse_band_reference(const std::string& text) {
  if (text == "trajectory") return BandReference::kTrajectory;
  if (text == "pair") return BandReference::kPair;
  return std::nullopt;
}

std::optional<BandStatistic> parse_band_statistic(const std::string& text) {
  if (text == "extremes") return BandStatistic::kExtremes;
  if (text == "last") return BandStatistic::kLast;
  return std::nullopt;
}

std::optional<BandShape> parse_band_shape(const std::string& text) {
  if (text == "constant") return BandShape::kConstant;
  if (text == "functional") return BandShape::kFunctional;
  return std::nullopt;
}

double BandProfile::standardize(std::int64_t t, double score) const {
  if (empty()) return score;
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(t), mean.size() - 1);
  return (score - mean[i]) / sd[i];
}

double BandProfile::unstandardize(std::int64_t t, double z) const {
  if (empty()) return z;
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(t), mean.size() - 1);
  return mean[i] + z * sd[i];
}

void check_profile_videos(std::size_t videos, const std::string& what) {
  if (videos < 2) {
    throw DataError(
        fmt::format("{}: a functional band needs the scores of at least 2 statistics "
                    "videos, got {}",
                    what, videos));
  }
}

BandProfile fit_band_profile(const std::vector<std::vector<double>>& trajectories,
                             const std::string& what) {
  check_profile_videos(trajectories.size(), what);
  std::vector<std::size_t> lengths;
  for (const auto& trajectory : trajectories) {
    for (double s : trajectory) {
      if (!std::isfinite(s))
        throw DataError(fmt::format("{}: a statistics video has a non-finite score ({})", what, s));
    }
    lengths.push_back(trajectory.size());
  }
  std::sort(lengths.rbegin(), lengths.rend());
  const std::size_t pairs = lengths[1];  // the pairs that at least 2 trajectories reach
  if (pairs == 0) throw DataError(what + ": the statistics videos have no scored pairs");
  BandProfile profile;
  profile.videos = static_cast<std::int64_t>(trajectories.size());
  for (std::size_t t = 0; t < pairs; ++t) {
    double sum = 0, n = 0;
    for (const auto& trajectory : trajectories) {
      if (t >= trajectory.size()) continue;
      sum += trajectory[t];
      ++n;
    }
    const double mean = sum / n;
    double squares = 0;
    for (const auto& trajectory : trajectories) {
      if (t < trajectory.size()) squares += (trajectory[t] - mean) * (trajectory[t] - mean);
    }
    profile.mean.push_back(mean);
    profile.sd.push_back(std::sqrt(squares / (n - 1)));
  }
  std::vector<double> sorted = profile.sd;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double floor = std::max(1e-12, kProfileSdFloor * sorted[sorted.size() / 2]);
  for (double& sd : profile.sd)
    sd = std::max(sd, floor);
  return profile;
}

std::vector<double> BandProfile::standardized(const std::vector<double>& pair_scores) const {
  std::vector<double> out(pair_scores.size());
  for (std::size_t t = 0; t < pair_scores.size(); ++t)
    out[t] = standardize(static_cast<std::int64_t>(t), pair_scores[t]);
  return out;
}

std::vector<double> MetricBand::banded(const std::vector<double>& pair_scores) const {
  // Pair by pair, so that a whole trajectory and a live one are banded by the same statements.
  BandedScores pairs(*this);
  std::vector<double> out;
  out.reserve(pair_scores.size());
  for (double score : pair_scores)
    out.push_back(pairs.push(score));
  return out;
}

std::pair<double, double> MetricBand::trajectory(const std::vector<double>& banded_scores) const {
  const double max = trajectory_score(banded_scores);  // DataError when empty or NaN
  if (statistic == BandStatistic::kExtremes) return {max, trajectory_minimum(banded_scores)};
  return {banded_scores.back(), banded_scores.back()};
}

double BandedScores::push(double score) {
  const double z = band_->profile.standardize(t_++, score);
  if (band_->window == 1) return z;
  recent_.push_back(z);
  if (static_cast<std::int64_t>(recent_.size()) > band_->window) recent_.pop_front();
  double sum = 0.0;  // in order: the mean of the last min(window, t+1) standardised scores
  for (double v : recent_)
    sum += v;
  return sum / static_cast<double>(recent_.size());
}

ConformalThreshold MetricBand::threshold(double q) const {
  return threshold(q, method);
}

namespace {

ConformalThreshold upper_threshold_of(const std::vector<double>& maxima, double q,
                                      QuantileMethod rule, const MetricBand& band) {
  ConformalThreshold t = conformal_threshold(maxima, tail_level(q, band.test), rule, band.metric);
  t.quantile = q;
  return t;
}

ConformalThreshold lower_threshold_of(const std::vector<double>& minima, double q,
                                      QuantileMethod rule, const MetricBand& band) {
  if (band.test == ScoreTest::kOneSided) {
    return ConformalThreshold{q, 0, -std::numeric_limits<double>::infinity()};
  }
  ConformalThreshold t = wmfc::lower_threshold(minima, tail_level(q, band.test), rule, band.metric);
  t.quantile = q;
  return t;
}

double p_value_of(const std::vector<double>& maxima, const std::vector<double>& minima,
                  double max_score, double min_score, ScoreTest test) {
  const double upper = conformal_p_value(maxima, max_score);
  if (test == ScoreTest::kOneSided) return upper;
  return two_sided_p_value(upper, conformal_lower_p_value(minima, min_score));
}

}  // namespace

ConformalThreshold MetricBand::threshold(double q, QuantileMethod rule) const {
  return upper_threshold_of(scores, q, rule, *this);
}

ConformalThreshold MetricBand::lower_threshold(double q) const {
  return lower_threshold(q, method);
}

ConformalThreshold MetricBand::lower_threshold(double q, QuantileMethod rule) const {
  return lower_threshold_of(minima, q, rule, *this);
}

double MetricBand::p_value(double max_score, double min_score) const {
  return p_value_of(scores, minima, max_score, min_score, test);
}

const std::vector<double>& MetricBand::maxima_at(std::int64_t t) const {
  if (reference == BandReference::kTrajectory) return scores;
  if (pair_maxima_.empty()) throw RuntimeError(metric + ": a per-pair band was not indexed");
  return pair_maxima_[std::min<std::size_t>(static_cast<std::size_t>(t), pair_maxima_.size() - 1)];
}

const std::vector<double>& MetricBand::minima_at(std::int64_t t) const {
  if (reference == BandReference::kTrajectory || test == ScoreTest::kOneSided) return minima;
  if (pair_minima_.empty()) throw RuntimeError(metric + ": a per-pair band was not indexed");
  return pair_minima_[std::min<std::size_t>(static_cast<std::size_t>(t), pair_minima_.size() - 1)];
}

ConformalThreshold MetricBand::threshold_at(std::int64_t t, double q, QuantileMethod rule) const {
  return upper_threshold_of(maxima_at(t), q, rule, *this);
}

ConformalThreshold MetricBand::lower_threshold_at(std::int64_t t, double q,
                                                  QuantileMethod rule) const {
  return lower_threshold_of(minima_at(t), q, rule, *this);
}

double MetricBand::p_value_at(std::int64_t t, double max_score, double min_score) const {
  return p_value_of(maxima_at(t), minima_at(t), max_score, min_score, test);
}

void MetricBand::index_pairs() {
  pair_maxima_.clear();
  pair_minima_.clear();
  if (reference == BandReference::kTrajectory) return;
  if (trajectories.size() != scores.size() || videos.size() != scores.size()) {
    throw DataError(fmt::format(
        "{}: a per-pair band needs one banded trajectory per calibration video, got {} for {} "
        "videos",
        metric, trajectories.size(), scores.size()));
  }
  std::size_t pairs = 0;
  for (std::size_t v = 0; v < trajectories.size(); ++v) {
    const std::vector<double>& banded = trajectories[v];
    for (double s : banded) {
      if (!std::isfinite(s))
        throw DataError(fmt::format("{}: video {}'s trajectory holds {}", metric, videos[v], s));
    }
    if (banded.empty() || trajectory(banded).first != scores[v]) {
      throw DataError(fmt::format(
          "{}: video {}'s trajectory does not end in its score {} (its statistic is {})", metric,
          videos[v], scores[v], banded.empty() ? std::nan("") : trajectory(banded).first));
    }
    pairs = std::max(pairs, banded.size());
  }
  // Per video the statistic of its first t+1 pairs, carried past its end; then sorted per pair.
  const std::size_t n = trajectories.size();
  std::vector<double> running_max(n), running_min(n);
  for (std::size_t t = 0; t < pairs; ++t) {
    for (std::size_t v = 0; v < n; ++v) {
      const std::vector<double>& banded = trajectories[v];
      if (t >= banded.size()) continue;
      const double s = banded[t];
      const bool restart = t == 0 || statistic == BandStatistic::kLast;
      running_max[v] = restart ? s : std::max(running_max[v], s);
      running_min[v] = restart ? s : std::min(running_min[v], s);
    }
    pair_maxima_.push_back(running_max);
    std::sort(pair_maxima_.back().begin(), pair_maxima_.back().end());
    if (test == ScoreTest::kTwoSided) {
      pair_minima_.push_back(running_min);
      std::sort(pair_minima_.back().begin(), pair_minima_.back().end());
    }
  }
}

namespace {

// (video, score) pairs sorted by score, then id, into parallel lists.
void sort_into(std::vector<std::pair<std::string, double>> video_scores,
               std::vector<std::string>& videos, std::vector<double>& scores,
               const std::string& what) {
  std::sort(video_scores.begin(), video_scores.end(), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second < b.second : a.first < b.first;
  });
  for (auto& [video, score] : video_scores) {
    videos.push_back(video);
    scores.push_back(score);
  }
  check_sorted_scores(scores, what);
}

}  // namespace

MetricBand make_band(std::string metric, std::vector<std::pair<std::string, double>> video_scores,
                     QuantileMethod method) {
  MetricBand band;
  band.metric = std::move(metric);
  band.method = method;
  sort_into(std::move(video_scores), band.videos, band.scores, band.metric);
  return band;
}

MetricBand make_two_sided_band(std::string metric,
                               std::vector<std::pair<std::string, double>> video_maxima,
                               std::vector<std::pair<std::string, double>> video_minima,
                               QuantileMethod method) {
  if (video_maxima.size() != video_minima.size()) {
    throw DataError(metric + ": a two-sided band needs one minimum per maximum, got " +
                    std::to_string(video_maxima.size()) + " maxima and " +
                    std::to_string(video_minima.size()) + " minima");
  }
  MetricBand band = make_band(std::move(metric), std::move(video_maxima), method);
  band.test = ScoreTest::kTwoSided;
  sort_into(std::move(video_minima), band.minima_videos, band.minima, band.metric + " minima");
  return band;
}

const ModelBands& Bands::model(VideoClass model) const {
  model_key(model);
  return model == VideoClass::kSuccess ? success : failure;
}

const MetricBand& Bands::band(VideoClass model_class, const std::string& metric) const {
  const auto& metrics = model(model_class).metrics;
  const auto it = metrics.find(metric);
  if (it == metrics.end()) {
    throw DataError((file.empty() ? std::string("bands") : file.string()) + ": no " +
                    model_key(model_class) + " band for metric '" + metric +
                    "'; run `wmfc calibrate` with that metric");
  }
  return it->second;
}

const LatentStatistics& Bands::statistics(VideoClass model_class, const std::string& name) const {
  const auto& stats = model(model_class).statistics;
  const auto it = stats.find(name);
  if (it == stats.end()) {
    throw DataError((file.empty() ? std::string("bands") : file.string()) + ": no " +
                    model_key(model_class) + " statistics '" + name + "'");
  }
  return it->second;
}

void write_bands(const Bands& bands, const fs::path& file) {
  json doc = {{"format_version", kBandsFormatVersion},
              {"kind", kBandsKind},
              {"quantiles", bands.quantiles},
              {"provenance",
               {{"config", bands.provenance.config},
                {"tokenizer", bands.provenance.tokenizer},
                {"success_model", bands.provenance.success_model},
                {"failure_model", bands.provenance.failure_model}}},
              {"experiment", bands.experiment}};
  if (bands.experiment_paths_relative) doc["experiment_paths"] = "relative_to_bands_file";
  std::uintmax_t total = 0;
  std::set<std::string> stats_files;
  for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
    const std::string key = model_key(c);
    const ModelBands& m = bands.model(c);
    json metrics = json::object();
    for (const auto& [metric, band] : m.metrics)
      metrics[metric] = band_json(band, bands.quantiles, key);
    json statistics = json::object();
    for (const auto& [name, stats] : m.statistics) {
      const StatsFile saved = save_stats_file(stats, file, key, name);
      stats_files.insert(saved.name);
      total += fs::file_size(file.parent_path() / saved.name);
      statistics[name] = {{"file", saved.name},
                          {"hash", saved.hash},
                          {"dim", stats.dim()},
                          {"subspace_dims", stats.subspace_dims()},
                          {"pca", !stats.full()},
                          {"explained_variance", stats.explained_variance()},
                          {"shrinkage", stats.shrinkage()},
                          {"n_samples", stats.n_samples()}};
    }
    doc["models"][key] = {{"calibration", m.calibration},
                          {"stats_split", m.stats_split},
                          {"metrics", metrics},
                          {"statistics", statistics}};
  }
  const std::string text = doc.dump(1) + "\n";
  atomic_write_text(file, text);
  remove_stale_stats_files(file, stats_files);
  total += text.size();
  if (total > kSizeBudget) {
    spdlog::warn(
        "{}: bands and statistics take {:.1f} MB, above the 5 MB budget; lower "
        "calibration.pca_dims",
        file.string(), static_cast<double>(total) / (1024.0 * 1024.0));
  }
}

Bands read_bands(const fs::path& file) {
  const Reader r(file);
  json doc;
  try {
    doc = json::parse(read_text(file));
  } catch (const json::exception& e) {  // parse errors, and numbers beyond double's range
    throw DataError(file.string() + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object() || doc.value("kind", std::string()) != kBandsKind) {
    throw DataError(file.string() + ": not a wmfc bands file (kind is not '" + kBandsKind + "')");
  }
  const int version = r.get<int>(doc, "format_version", "");
  check_format_version(file, "bands", version, kBandsFormatVersion);
  Bands bands;
  bands.file = file;
  bands.quantiles = r.get<std::vector<double>>(doc, "quantiles", "");
  const json& prov = r.at(doc, "provenance", "");
  bands.provenance.config = r.get<std::string>(prov, "config", "provenance");
  bands.provenance.tokenizer = r.get<std::string>(prov, "tokenizer", "provenance");
  bands.provenance.success_model = r.get<std::string>(prov, "success_model", "provenance");
  bands.provenance.failure_model = r.get<std::string>(prov, "failure_model", "provenance");
  bands.experiment = doc.value("experiment", std::string());
  if (doc.contains("experiment_paths")) {
    if (r.get<std::string>(doc, "experiment_paths", "") != "relative_to_bands_file") {
      throw DataError(file.string() + ": experiment_paths: must be 'relative_to_bands_file'");
    }
    bands.experiment_paths_relative = true;
  }
  const json& models = r.at(doc, "models", "");
  for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
    const std::string key = model_key(c);
    const std::string path = "models." + key;
    const json& node = r.at(models, key, "models");
    ModelBands& m = c == VideoClass::kSuccess ? bands.success : bands.failure;
    m.calibration = r.get<std::string>(node, "calibration", path);
    m.stats_split = r.get<std::string>(node, "stats_split", path);
    for (const auto& [metric, band] : r.at(node, "metrics", path).items()) {
      m.metrics[metric] =
          band_from_json(r, band, metric, path + ".metrics." + metric, version, bands.quantiles);
    }
    for (const auto& [name, entry] : r.at(node, "statistics", path).items()) {
      const std::string at = path + ".statistics." + name;
      const fs::path sibling = file.parent_path() / r.get<std::string>(entry, "file", at);
      if (!fs::exists(sibling)) r.fail(at, "statistics file " + sibling.string() + " not found");
      const std::string recorded = r.get<std::string>(entry, "hash", at);
      const std::string actual = hash_file(sibling);
      if (recorded != actual) {
        throw DataError(sibling.string() + ": content hash " + actual + " differs from the hash " +
                        recorded + " that " + file.string() +
                        " records: the statistics belong to another calibration");
      }
      m.statistics.emplace(name, LatentStatistics::load(sibling));
    }
  }
  return bands;
}

std::vector<ThresholdNote> infinite_threshold_notes(const Bands& bands,
                                                    const std::vector<std::string>& metrics,
                                                    const std::vector<double>& quantiles) {
  std::vector<ThresholdNote> notes;
  for (double q : quantiles) {
    std::int64_t total = 0, infinite = 0;
    bool detectors = false;
    double level = q;        // the tails' level: (1+q)/2 for two-sided bands
    bool two_sided = false;  // the lower thresholds are then −inf as well
    std::string sizes;       // "success n=9, failure n=9" over the bands with an infinite threshold
    for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
      std::set<std::int64_t> ns;
      for (const auto& [metric, band] : bands.model(c).metrics) {
        if (!metrics.empty() && std::find(metrics.begin(), metrics.end(), metric) == metrics.end())
          continue;
        ++total;
        if (!band.threshold(q, QuantileMethod::kConformal).infinite()) continue;
        ++infinite;
        ns.insert(band.n());
        level = std::max(level, tail_level(q, band.test));
        two_sided = two_sided || band.test == ScoreTest::kTwoSided;
        detectors = detectors || band.method == QuantileMethod::kConformal;
      }
      if (ns.empty()) continue;
      sizes += fmt::format("{}{} n={}", sizes.empty() ? "" : ", ", to_string(c), *ns.begin());
      if (ns.size() > 1) sizes += fmt::format("-{}", *ns.rbegin());
    }
    if (infinite == 0) continue;
    const std::int64_t need = min_calibration_size(level);
    std::string cause = need == std::numeric_limits<std::int64_t>::max()
                            ? std::string("ceil((n+1)q) = n+1 > n whatever n")
                            : fmt::format("{}; a finite one needs n >= {}", sizes, need);
    if (level != q) cause += fmt::format("; two-sided, each tail at level {}", level);
    const std::string which =
        fmt::format("q={}: {} conformal thresholds are {} for {} of {} bands ({})", q,
                    detectors ? "the detectors'" : "the coverage table's",
                    two_sided ? "±inf" : "+inf", infinite, total, cause);
    notes.push_back(
        {detectors,
         which + (detectors ? ": those detectors never fire and the (0,0) p-value rule decides; "
                              "calibrate on more videos or set calibration.quantile_method: "
                              "empirical (the paper's rule)"
                            : ", so its coverage there is 1 by construction")});
  }
  return notes;
}

void check_provenance(const Bands& bands, const Provenance& expected) {
  struct Field {
    const char* what;
    const char* key;
    const std::string& recorded;
    const std::string& loaded;
  };
  const Field fields[] = {
      {"config", "config", bands.provenance.config, expected.config},
      {"tokenizer", "tokenizer", bands.provenance.tokenizer, expected.tokenizer},
      {"success model", "success_model", bands.provenance.success_model, expected.success_model},
      {"failure model", "failure_model", bands.provenance.failure_model, expected.failure_model},
  };
  std::string differences;
  for (const Field& f : fields) {
    if (f.loaded.empty() || f.loaded == f.recorded) continue;
    if (!differences.empty()) differences += "; ";
    differences += std::string("a different ") + f.what + " (" + f.key + " hash " +
                   (f.recorded.empty() ? std::string("not recorded") : f.recorded) +
                   " in the bands, " + f.loaded + " loaded)";
  }
  if (!differences.empty()) {
    const std::string name = bands.file.empty() ? std::string("bands") : bands.file.string();
    throw DataError(name + ": bands were calibrated with " + differences +
                    "; run `wmfc calibrate` again");
  }
}

}  // namespace wmfc

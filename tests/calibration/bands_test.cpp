#include "calibration/bands.h"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/resource.h>

#include <cmath>
#include <filesystem>

#include "core/artifacts.h"
#include "core/errors.h"
#include "tests/calibration/test_helpers.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::Bands;
using wmfc::QuantileMethod;
using wmfc::VideoClass;
using wmfc::testing::error_of;
using wmfc::testing::TempDir;

namespace {

Bands sample_bands() {
  torch::manual_seed(9);
  Bands b;
  b.quantiles = {0.9, 0.95, 1.0};
  b.provenance = {"c0ffee0000000001", "70ce000000000002", "5ucce55000000003", "fa11000000000004"};
  std::vector<std::pair<std::string, double>> s, f;
  for (int i = 0; i < 12; ++i)
    s.emplace_back("s" + std::to_string(i), 0.1 * ((i * 7) % 12));
  for (int i = 0; i < 25; ++i)
    f.emplace_back("f" + std::to_string(i), 1.0 + 0.5 * ((i * 3) % 25));
  b.success.calibration = "calib split, class success, 12 videos";
  b.success.stats_split = "train";
  b.success.metrics["latent_pred_error"] =
      wmfc::make_band("latent_pred_error", s, QuantileMethod::kConformal);
  b.success.metrics["mahalanobis"] = wmfc::make_band("mahalanobis", f, QuantileMethod::kEmpirical);
  b.success.statistics["latent"] =
      wmfc::LatentStatistics::fit(torch::randn({40, 30}), wmfc::LatentStatsOptions{6});
  b.success.statistics["frame_stats"] =
      wmfc::LatentStatistics::fit(torch::rand({40, 7}), wmfc::LatentStatsOptions{0});
  b.failure.calibration = "calib split, class failure, 25 videos";
  b.failure.stats_split = "train";
  b.failure.metrics["latent_pred_error"] =
      wmfc::make_band("latent_pred_error", f, QuantileMethod::kConformal);
  b.failure.metrics["mahalanobis"] = wmfc::make_band("mahalanobis", s, QuantileMethod::kEmpirical);
  b.failure.statistics["latent"] =
      wmfc::LatentStatistics::fit(torch::randn({40, 30}) + 1.0, wmfc::LatentStatsOptions{6});
  return b;
}

}  // namespace

TEST(MetricBand, MakeBandSortsScoresWithTheirVideos) {
  const auto band = wmfc::make_band("l2_to_mean", {{"b", 3.0}, {"a", 1.0}, {"c", 2.0}, {"d", 1.0}},
                                    QuantileMethod::kConformal);
  EXPECT_EQ(band.scores, (std::vector<double>{1.0, 1.0, 2.0, 3.0}));
  EXPECT_EQ(band.videos, (std::vector<std::string>{"a", "d", "c", "b"}));
  EXPECT_EQ(band.n(), 4);
  EXPECT_EQ(band.threshold(0.5).eta, 2.0);              // k = ceil(5 * 0.5) = 3
  EXPECT_DOUBLE_EQ(band.p_value(2.0, 2.0), 3.0 / 5.0);  // one-sided: the minimum is unused
}

TEST(Bands, RoundTripKeepsEverything) {
  TempDir dir;
  const Bands b = sample_bands();
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(b, file);
  // Each statistic in a file named by its content hash, as bands.json records it.
  const json doc = json::parse(wmfc::read_text(file));
  for (const auto& [model, name] :
       {std::pair{"success", "latent"}, std::pair{"success", "frame_stats"},
        std::pair{"failure", "latent"}}) {
    const std::string recorded = doc["models"][model]["statistics"][name]["file"];
    EXPECT_EQ(recorded, std::string("bands.") + model + "." + name + "." +
                            wmfc::hash_file(dir.path / recorded) + ".stats");
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 4);

  const Bands r = wmfc::read_bands(file);
  EXPECT_EQ(r.file, file);
  EXPECT_EQ(r.quantiles, b.quantiles);
  EXPECT_EQ(r.provenance.config, b.provenance.config);
  EXPECT_EQ(r.provenance.tokenizer, b.provenance.tokenizer);
  EXPECT_EQ(r.provenance.success_model, b.provenance.success_model);
  EXPECT_EQ(r.provenance.failure_model, b.provenance.failure_model);
  for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
    EXPECT_EQ(r.model(c).calibration, b.model(c).calibration);
    EXPECT_EQ(r.model(c).stats_split, "train");
    ASSERT_EQ(r.model(c).metrics.size(), 2u);
    for (const auto& [metric, band] : b.model(c).metrics) {
      const auto& got = r.band(c, metric);
      EXPECT_EQ(got.metric, metric);
      EXPECT_EQ(got.method, band.method);
      EXPECT_EQ(got.scores, band.scores);  // bit-exact through JSON
      EXPECT_EQ(got.videos, band.videos);
    }
    for (const auto& [name, stats] : b.model(c).statistics) {
      const auto& got = r.statistics(c, name);
      const torch::Tensor q = torch::randn({5, stats.dim()});
      EXPECT_TRUE(torch::equal(got.mahalanobis(q), stats.mahalanobis(q))) << name;
      EXPECT_EQ(got.shrinkage(), stats.shrinkage());
    }
  }
  // Stored thresholds, both rules whatever the band decides with. n = 12: conformal q = 0.9 →
  // k = ceil(11.7) = 12 (finite), q = 0.95 → k = 13 → null; empirical q = 0.9 → ceil(10.8) = 11,
  // q = 1 → 12, the maximum.
  const auto& scores = r.band(VideoClass::kSuccess, "latent_pred_error").scores;
  const json& t = doc["models"]["success"]["metrics"]["latent_pred_error"]["thresholds"];
  EXPECT_EQ(t[0]["quantile"], 0.9);
  EXPECT_EQ(t[0]["conformal"]["k"], 12);
  EXPECT_EQ(t[0]["conformal"]["eta"].get<double>(), scores[11]);
  EXPECT_EQ(t[1]["conformal"]["k"], 13);
  EXPECT_TRUE(t[1]["conformal"]["eta"].is_null());
  EXPECT_EQ(t[0]["empirical"]["k"], 11);
  EXPECT_EQ(t[0]["empirical"]["eta"].get<double>(), scores[10]);
  EXPECT_EQ(t[2]["empirical"]["k"], 12);
  EXPECT_EQ(t[2]["empirical"]["eta"].get<double>(), scores.back());
  EXPECT_EQ(doc["models"]["success"]["metrics"]["latent_pred_error"]["method"], "conformal");
  EXPECT_EQ(doc["models"]["success"]["metrics"]["mahalanobis"]["method"], "empirical");
  EXPECT_EQ(doc["models"]["success"]["statistics"]["latent"]["subspace_dims"], 6);
  EXPECT_EQ(doc["format_version"], wmfc::kBandsFormatVersion);
  std::uintmax_t total = 0;
  for (const auto& e : fs::directory_iterator(dir.path))
    total += e.file_size();
  EXPECT_LT(total, 5u * 1024u * 1024u);
}

TEST(Bands, RefusesBandsOfAnotherModel) {
  TempDir dir;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(sample_bands(), file);
  const Bands r = wmfc::read_bands(file);
  wmfc::Provenance same = r.provenance;
  EXPECT_NO_THROW(wmfc::check_provenance(r, same));
  EXPECT_NO_THROW(wmfc::check_provenance(r, {}));  // nothing to compare

  wmfc::Provenance other = same;
  other.failure_model = "0123456789abcdef";
  EXPECT_EQ(error_of([&] { wmfc::check_provenance(r, other); }),
            file.string() +
                ": bands were calibrated with a different failure model (failure_model hash "
                "fa11000000000004 in the bands, 0123456789abcdef loaded); run `wmfc calibrate` "
                "again");
  other.tokenizer = "ffffffffffffffff";
  EXPECT_EQ(error_of([&] { wmfc::check_provenance(r, other); }),
            file.string() +
                ": bands were calibrated with a different tokenizer (tokenizer hash "
                "70ce000000000002 in the bands, ffffffffffffffff loaded); a different failure "
                "model (failure_model hash fa11000000000004 in the bands, 0123456789abcdef "
                "loaded); run `wmfc calibrate` again");
  EXPECT_THROW(wmfc::check_provenance(r, other), wmfc::DataError);
}

TEST(Bands, RefusesANewerFormat) {
  TempDir dir;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(sample_bands(), file);
  json doc = json::parse(wmfc::read_text(file));
  doc["format_version"] = wmfc::kBandsFormatVersion + 1;
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() + ": bands format version 7 is newer than this wmfc reads (6)");
}

// A recalibration that fails half-way (here: a file-size limit, as a full disk, stops the second
// statistics file) leaves the previous bands whole: no file they refer to was rewritten. One
// that succeeds leaves only its own files.
TEST(Bands, FailedRecalibrationLeavesThePreviousBandsWhole) {
  TempDir dir;
  const fs::path file = dir.path / "bands.json";
  const Bands previous = sample_bands();
  wmfc::write_bands(previous, file);
  const std::string previous_text = wmfc::read_text(file);

  Bands next = sample_bands();
  torch::manual_seed(10);
  next.success.statistics["latent"] =
      wmfc::LatentStatistics::fit(torch::randn({40, 30}), wmfc::LatentStatsOptions{6});
  next.success.statistics.erase("frame_stats");
  next.failure.statistics["latent"] =  // far larger than the limit below
      wmfc::LatentStatistics::fit(torch::randn({400, 300}), wmfc::LatentStatsOptions{0});
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto handler = ::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of the signal
  rlimit small = saved;
  small.rlim_cur = 64 * 1024;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string message = error_of([&] { wmfc::write_bands(next, file); });
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::signal(SIGXFSZ, handler);
  EXPECT_NE(message.find(": cannot write: File too large"), std::string::npos) << message;
  EXPECT_EQ(wmfc::read_text(file), previous_text);
  const Bands read = wmfc::read_bands(file);  // every statistics file it names is intact
  EXPECT_TRUE(read.success.statistics.at("latent").mean().equal(
      previous.success.statistics.at("latent").mean()));

  wmfc::write_bands(next, file);
  EXPECT_EQ(wmfc::read_bands(file).success.statistics.count("frame_stats"), 0u);
  // bands.json and its two statistics files: the previous calibration's are gone.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 3);
}

TEST(Bands, RefusesDamagedFiles) {
  TempDir dir;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(sample_bands(), file);
  const std::string original = wmfc::read_text(file);

  // A statistics sibling from another calibration.
  const fs::path sibling =
      dir.path /
      json::parse(original)["models"]["failure"]["statistics"]["latent"]["file"].get<std::string>();
  const std::string sibling_bytes = wmfc::read_text(sibling);
  wmfc::LatentStatistics::fit(torch::randn({40, 30}), wmfc::LatentStatsOptions{6}).save(sibling);
  const std::string message = error_of([&] { wmfc::read_bands(file); });
  EXPECT_EQ(message.rfind(sibling.string() + ": content hash ", 0), 0u) << message;
  EXPECT_NE(message.find(" that " + file.string() +
                         " records: the statistics belong to another calibration"),
            std::string::npos)
      << message;
  wmfc::atomic_write_text(sibling, sibling_bytes);
  EXPECT_NO_THROW(wmfc::read_bands(file));

  // A hand-edited threshold.
  json doc = json::parse(original);
  doc["models"]["failure"]["metrics"]["latent_pred_error"]["thresholds"][0]["conformal"]["eta"] =
      0.5;
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.failure.metrics.latent_pred_error.thresholds: conformal threshold at "
                "q=0.9 is not the order statistic s_(k) of the stored scores");
  doc = json::parse(original);
  doc["models"]["failure"]["metrics"]["mahalanobis"]["thresholds"][2]["empirical"]["k"] = 13;
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.failure.metrics.mahalanobis.thresholds: empirical threshold at q=1 is "
                "not the order statistic s_(k) of the stored scores");

  // The file's quantiles edited, so that they no longer name the stored thresholds.
  doc = json::parse(original);
  doc["quantiles"] = {0.5};
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.latent_pred_error.thresholds: thresholds at q = 0.9, "
                "0.95, 1 but the file's quantiles are 0.5");

  // Unsorted scores, a missing key, not a bands file.
  doc = json::parse(original);
  doc["models"]["success"]["metrics"]["mahalanobis"]["scores"][0] = 1e9;
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.mahalanobis: scores: calibration scores are not sorted "
                "ascending at index 1");
  doc = json::parse(original);
  doc["models"].erase("failure");
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }), file.string() + ": models.failure: missing");
  wmfc::atomic_write_text(file, "{\"format_version\": 1}");
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() + ": not a wmfc bands file (kind is not 'wmfc-bands')");
  // Found by fuzz_bands (fuzz/regressions/fuzz_bands): a number beyond double's range escaped as
  // nlohmann::json's out_of_range.
  wmfc::atomic_write_text(file, "{\"format_version\": 1e400}");
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": not valid JSON: [json.exception.out_of_range.406] number overflow parsing "
                "'1e400'");
}

TEST(Bands, MissingBandIsADataError) {
  Bands b = sample_bands();
  b.file = "run/bands.json";
  EXPECT_EQ(error_of([&] { b.band(VideoClass::kFailure, "cosine_to_mean"); }),
            "run/bands.json: no failure band for metric 'cosine_to_mean'; run `wmfc calibrate` "
            "with that metric");
  EXPECT_EQ(error_of([&] { b.statistics(VideoClass::kFailure, "frame_stats"); }),
            "run/bands.json: no failure statistics 'frame_stats'");
}

// A version-1 file (one rule per band, in the threshold entries themselves) still reads.
TEST(Bands, ReadsFormatVersion1) {
  const fs::path file = fs::path(WMFC_SOURCE_DIR) / "tests/eval/data/bands_small.json";
  ASSERT_EQ(json::parse(wmfc::read_text(file))["format_version"], 1);
  const Bands b = wmfc::read_bands(file);
  const auto& band = b.band(VideoClass::kSuccess, "latent_pred_error");
  EXPECT_EQ(band.method, QuantileMethod::kConformal);
  ASSERT_EQ(band.n(), 10);
  EXPECT_EQ(band.threshold(0.9).eta, 1.0);  // k = ceil(11 · 0.9) = 10: the maximum
  EXPECT_TRUE(band.threshold(0.95).infinite());
  EXPECT_EQ(band.threshold(0.95, QuantileMethod::kEmpirical).eta, 1.0);  // ceil(9.5) = 10
  EXPECT_EQ(band.threshold(0.5, QuantileMethod::kEmpirical).eta, 0.5);   // ceil(5) = 5
  // A hand-edited version-1 threshold is still caught.
  TempDir dir;
  json doc = json::parse(wmfc::read_text(file));
  doc["models"]["success"]["metrics"]["latent_pred_error"]["thresholds"][0]["eta"] = 0.9;
  wmfc::atomic_write_text(dir.path / "bands.json", doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(dir.path / "bands.json"); }),
            (dir.path / "bands.json").string() +
                ": models.success.metrics.latent_pred_error.thresholds: conformal threshold at "
                "q=0.9 is not the order statistic s_(k) of the stored scores");
}

// One note per level, not one per band: sample_bands has n = 12 (success latent_pred_error,
// failure mahalanobis) and n = 25 (the other two), conformal rule for latent_pred_error only.
TEST(Bands, InfiniteThresholdsAreSummarisedPerCause) {
  const Bands b = sample_bands();
  EXPECT_TRUE(wmfc::infinite_threshold_notes(b, {}, {0.9}).empty());  // needs n >= 9
  const auto notes = wmfc::infinite_threshold_notes(b, {}, {0.9, 0.95, 1.0});
  ASSERT_EQ(notes.size(), 2u);
  // q = 0.95 needs n >= 19: the two bands of n = 12, one of them (latent_pred_error) decides
  // with the conformal rule, so the detectors never fire.
  EXPECT_TRUE(notes[0].detectors);
  EXPECT_EQ(notes[0].text,
            "q=0.95: the detectors' conformal thresholds are +inf for 2 of 4 bands (success n=12, "
            "failure n=12; a finite one needs n >= 19): those detectors never fire and the (0,0) "
            "p-value rule decides; calibrate on more videos or set calibration.quantile_method: "
            "empirical (the paper's rule)");
  EXPECT_EQ(notes[1].text,
            "q=1: the detectors' conformal thresholds are +inf for 4 of 4 bands (ceil((n+1)q) = "
            "n+1 > n whatever n): those detectors never fire and the (0,0) p-value rule decides; "
            "calibrate on more videos or set calibration.quantile_method: empirical (the paper's "
            "rule)");
  // Only the empirical-rule mahalanobis bands: the coverage table's thresholds, not the
  // detectors'; at q = 0.95 only the n = 12 band is infinite (n = 25 gives k = 25).
  const auto coverage = wmfc::infinite_threshold_notes(b, {"mahalanobis"}, {0.95, 1.0});
  ASSERT_EQ(coverage.size(), 2u);
  EXPECT_FALSE(coverage[0].detectors);
  EXPECT_EQ(coverage[0].text,
            "q=0.95: the coverage table's conformal thresholds are +inf for 1 of 2 bands (failure "
            "n=12; a finite one needs n >= 19), so its coverage there is 1 by construction");
  EXPECT_EQ(coverage[1].text,
            "q=1: the coverage table's conformal thresholds are +inf for 2 of 2 bands "
            "(ceil((n+1)q) = n+1 > n whatever n), so its coverage there is 1 by construction");
}

// A two-sided band keeps the calibration minima beside the maxima: η from the maxima, η_lo from
// the minima, each at the tail level (1+q)/2. Here n = 12: at q = 0.9 the tail level is 0.95,
// empirical k = ceil(11.4) = 12 (the maximum, and the smallest minimum), conformal k = 13 (±inf).
TEST(Bands, TwoSidedRoundTrip) {
  std::vector<std::pair<std::string, double>> maxima, minima;
  for (int i = 0; i < 12; ++i) {
    maxima.emplace_back("v" + std::to_string(i), 1.0 + 0.25 * ((i * 5) % 12));
    minima.emplace_back("v" + std::to_string(i), 0.1 * ((i * 7) % 12));
  }
  const auto band =
      wmfc::make_two_sided_band("reconstruction_error", maxima, minima, QuantileMethod::kEmpirical);
  EXPECT_EQ(band.test, wmfc::ScoreTest::kTwoSided);
  EXPECT_EQ(band.minima.front(), 0.0);
  EXPECT_EQ(band.minima_videos.front(), "v0");
  EXPECT_EQ(band.threshold(0.9).eta, band.scores.back());
  EXPECT_EQ(band.threshold(0.9).quantile, 0.9);
  EXPECT_EQ(band.lower_threshold(0.9).eta, 0.0);
  EXPECT_TRUE(band.threshold(0.9, QuantileMethod::kConformal).infinite());
  EXPECT_TRUE(band.lower_threshold(0.9, QuantileMethod::kConformal).infinite());
  // q = 0.5: tail level 0.75, empirical k = 9 → η = s_(9), η_lo = m_(4) (= 0.3).
  EXPECT_EQ(band.threshold(0.5).eta, band.scores[8]);
  EXPECT_DOUBLE_EQ(band.lower_threshold(0.5).eta, 0.3);
  // p-value: the nearer tail, doubled. max 1.0 (all 12 maxima >= it: p_hi = 1), min 0.05 (one
  // minimum <= it: p_lo = 2/13) → 4/13.
  EXPECT_DOUBLE_EQ(band.p_value(1.0, 0.05), 4.0 / 13.0);
  // One-sided bands: η_lo = −inf, the minimum is unused.
  const auto one = wmfc::make_band("reconstruction_error", maxima, QuantileMethod::kEmpirical);
  EXPECT_EQ(one.lower_threshold(0.9).eta, -std::numeric_limits<double>::infinity());
  EXPECT_DOUBLE_EQ(one.p_value(1.0, 0.05), 1.0);

  TempDir dir;
  Bands b = sample_bands();
  b.success.metrics["reconstruction_error"] = band;
  b.failure.metrics["reconstruction_error"] = band;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(b, file);
  const json doc = json::parse(wmfc::read_text(file));
  const json& node = doc["models"]["success"]["metrics"]["reconstruction_error"];
  EXPECT_EQ(node["test"], "two_sided");
  EXPECT_EQ(node["minima"].size(), 12u);
  EXPECT_EQ(node["thresholds"][0]["empirical"]["k_low"], 12);
  EXPECT_EQ(node["thresholds"][0]["empirical"]["eta_low"], 0.0);
  EXPECT_TRUE(node["thresholds"][0]["conformal"]["eta_low"].is_null());
  EXPECT_EQ(doc["models"]["success"]["metrics"]["mahalanobis"]["test"], "one_sided");
  EXPECT_FALSE(
      doc["models"]["success"]["metrics"]["mahalanobis"]["thresholds"][0]["empirical"].contains(
          "eta_low"));
  const Bands r = wmfc::read_bands(file);
  const auto& got = r.band(VideoClass::kFailure, "reconstruction_error");
  EXPECT_EQ(got.test, wmfc::ScoreTest::kTwoSided);
  EXPECT_EQ(got.minima, band.minima);
  EXPECT_EQ(got.minima_videos, band.minima_videos);

  // A hand-edited lower threshold, a short list of minima.
  json edited = doc;
  edited["models"]["success"]["metrics"]["reconstruction_error"]["thresholds"][1]["empirical"]
        ["eta_low"] = 0.2;
  wmfc::atomic_write_text(file, edited.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.reconstruction_error.thresholds: empirical threshold at "
                "q=0.95 is not the order statistic s_(k) of the stored scores");
  edited = doc;
  edited["models"]["success"]["metrics"]["reconstruction_error"]["minima"].erase(0);
  wmfc::atomic_write_text(file, edited.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.reconstruction_error.minima: must hold n = 12 values, "
                "got 11");
  EXPECT_EQ(
      error_of([&] {
        wmfc::make_two_sided_band("latent_std", maxima, {{"v0", 1.0}}, QuantileMethod::kEmpirical);
      }),
      "latent_std: a two-sided band needs one minimum per maximum, got 12 maxima and 1 "
      "minima");
}

// μ_t and σ_t per pair over the trajectories that reach it (sample sd, n − 1), up to the last
// pair two of them reach; σ floored at a tenth of the median σ.
TEST(BandProfile, FitsMeanAndSdPerPair) {
  const std::vector<std::vector<double>> trajectories = {
      {1.0, 2.0, 5.0, 9.0, 7.0}, {3.0, 2.0, 7.0, 11.0}, {2.0, 2.0, 6.0}};
  const wmfc::BandProfile p = wmfc::fit_band_profile(trajectories, "test band");
  EXPECT_EQ(p.videos, 3);
  ASSERT_EQ(p.mean.size(), 4u);  // pair 4 is reached by one trajectory only
  EXPECT_EQ(p.mean, (std::vector<double>{2.0, 2.0, 6.0, 10.0}));
  // σ: 1, 0 (floored), 1, √2; median of {1, 0, 1, √2} (upper middle) = 1 → floor 0.1.
  EXPECT_DOUBLE_EQ(p.sd[0], 1.0);
  EXPECT_DOUBLE_EQ(p.sd[1], wmfc::kProfileSdFloor);
  EXPECT_DOUBLE_EQ(p.sd[2], 1.0);
  EXPECT_DOUBLE_EQ(p.sd[3], std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(p.standardize(2, 8.0), 2.0);
  EXPECT_DOUBLE_EQ(p.standardize(9, 10.0 + 3 * std::sqrt(2.0)), 3.0);  // past the end: last pair
  EXPECT_DOUBLE_EQ(p.unstandardize(0, 2.5), 4.5);
  const std::vector<double> z = p.standardized({2.0, 2.2, 6.0});
  ASSERT_EQ(z.size(), 3u);
  EXPECT_EQ(z[0], 0.0);
  EXPECT_DOUBLE_EQ(z[1], 2.0);
  EXPECT_EQ(z[2], 0.0);
  EXPECT_EQ(wmfc::BandProfile{}.standardize(3, 7.5), 7.5);  // constant band: the identity

  EXPECT_EQ(error_of([] {
              wmfc::fit_band_profile({{1.0, 2.0}}, "success band of x");
            }),
            "success band of x: a functional band needs the scores of at least 2 statistics "
            "videos, got 1");
  EXPECT_EQ(error_of([] {
              wmfc::fit_band_profile({{1.0}, {NAN}}, "b");
            }),
            "b: a statistics video has a non-finite score (nan)");
}

TEST(Bands, FunctionalBandRoundTrip) {
  TempDir dir;
  Bands b = sample_bands();
  wmfc::MetricBand& band = b.success.metrics["latent_pred_error"];
  band.profile = wmfc::fit_band_profile({{1.0, 2.0, 4.0}, {3.0, 2.5, 6.0}}, "test band");
  EXPECT_EQ(band.shape(), wmfc::BandShape::kFunctional);
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(b, file);
  json doc = json::parse(wmfc::read_text(file));
  const json& node = doc["models"]["success"]["metrics"]["latent_pred_error"];
  EXPECT_EQ(node["shape"], "functional");
  EXPECT_EQ(node["profile"]["videos"], 2);
  EXPECT_EQ(doc["models"]["success"]["metrics"]["mahalanobis"]["shape"], "constant");
  EXPECT_FALSE(doc["models"]["success"]["metrics"]["mahalanobis"].contains("profile"));
  const Bands r = wmfc::read_bands(file);
  const auto& got = r.band(VideoClass::kSuccess, "latent_pred_error");
  EXPECT_EQ(got.profile.mean, band.profile.mean);
  EXPECT_EQ(got.profile.sd, band.profile.sd);
  EXPECT_EQ(got.banded({2.0, 2.25, 5.0}), band.banded({2.0, 2.25, 5.0}));
  EXPECT_EQ(r.band(VideoClass::kSuccess, "mahalanobis").shape(), wmfc::BandShape::kConstant);

  doc["models"]["success"]["metrics"]["latent_pred_error"]["profile"]["sd"][1] = 0.0;
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.latent_pred_error.profile: pair 1: mean 2.25 and sd 0 "
                "must be finite, sd > 0");
  doc["models"]["success"]["metrics"]["latent_pred_error"]["shape"] = "wavy";
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.latent_pred_error.shape: must be constant|functional");
}

// A band's window: the trailing mean over the last w (standardised) scores, the same doubles at
// once and pair by pair; stored per band, 1 in a version-3 file, refused below 1.
TEST(Bands, BandWindowIsATrailingMeanThatRoundTrips) {
  wmfc::MetricBand constant;
  constant.window = 2;
  EXPECT_EQ(constant.banded({4.0, 0.0, 6.0, 2.0}), (std::vector<double>{4.0, 2.0, 3.0, 4.0}));
  wmfc::MetricBand functional;
  functional.profile = wmfc::fit_band_profile({{1.0, 2.0, 4.0}, {3.0, 2.5, 6.0}}, "test band");
  functional.window = 7;
  torch::manual_seed(3);
  const torch::Tensor random = torch::randn({200}, torch::kFloat64);
  const std::vector<double> raw(random.data_ptr<double>(), random.data_ptr<double>() + 200);
  const std::vector<double> z = functional.profile.standardized(raw);
  std::vector<double> streamed;
  wmfc::BandedScores stream(functional);
  for (double s : raw)
    streamed.push_back(stream.push(s));
  EXPECT_EQ(streamed, functional.banded(raw));  // bit for bit
  EXPECT_DOUBLE_EQ(streamed[2], (z[0] + z[1] + z[2]) / 3);
  EXPECT_DOUBLE_EQ(streamed[150],
                   (z[144] + z[145] + z[146] + z[147] + z[148] + z[149] + z[150]) / 7);

  TempDir dir;
  Bands b = sample_bands();
  b.success.metrics["latent_pred_error"].window = 5;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(b, file);
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "latent_pred_error").window, 5);
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "mahalanobis").window, 1);
  json doc = json::parse(wmfc::read_text(file));
  json& node = doc["models"]["success"]["metrics"]["latent_pred_error"];
  node["window"] = 0;
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.latent_pred_error.window: must be a number of pairs >= "
                "1, got 0");
  node.erase("window");
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() + ": models.success.metrics.latent_pred_error.window: missing");
  doc["format_version"] = 3;  // before band windows: every band compares the pair's own score
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "latent_pred_error").window, 1);
}

// A band's statistic (calibration.band_statistic) is stored per band; a version-4 file holds the
// extremes; anything else is refused, naming the key.
TEST(Bands, BandStatisticRoundTrips) {
  TempDir dir;
  Bands b = sample_bands();
  b.success.metrics["latent_pred_error"].statistic = wmfc::BandStatistic::kLast;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(b, file);
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "latent_pred_error").statistic,
            wmfc::BandStatistic::kLast);
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "mahalanobis").statistic,
            wmfc::BandStatistic::kExtremes);
  json doc = json::parse(wmfc::read_text(file));
  json& node = doc["models"]["success"]["metrics"]["latent_pred_error"];
  EXPECT_EQ(node["statistic"], "last");
  node["statistic"] = "mean";
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.latent_pred_error.statistic: must be extremes|last");
  node.erase("statistic");
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() + ": models.success.metrics.latent_pred_error.statistic: missing");
  doc["format_version"] = 4;  // before band statistics: the extremes
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "latent_pred_error").statistic,
            wmfc::BandStatistic::kExtremes);
}

// calibration.band_reference: pair. A band keeps each calibration video's banded trajectory and
// compares pair t with their statistics of their first t+1 pairs: under `last` their values at
// t, under the extremes their running maxima; a video shorter than t+1 pairs counts with its
// whole trajectory, and past the longest the band is the whole trajectories'. By hand, three
// videos, one-sided, the conformal rule at q = 0.5 (rank ⌈4·0.5⌉ = 2).
TEST(Bands, APerPairBandComparesEachPairWithTheCalibrationVideosThen) {
  const std::vector<std::vector<double>> banded = {{5.0, 1.0, 2.0}, {0.0, 4.0}, {3.0, 3.0, 6.0}};
  const std::vector<std::string> ids = {"a", "b", "c"};
  const auto per_pair = [&](wmfc::BandStatistic statistic) {
    wmfc::MetricBand shape;
    shape.statistic = statistic;
    std::vector<std::pair<std::string, double>> scores;
    for (std::size_t v = 0; v < ids.size(); ++v)
      scores.emplace_back(ids[v], shape.trajectory(banded[v]).first);
    wmfc::MetricBand band = wmfc::make_band("frame_stats", scores, QuantileMethod::kConformal);
    band.statistic = statistic;
    band.reference = wmfc::BandReference::kPair;
    for (const std::string& id : band.videos)
      band.trajectories.push_back(banded[static_cast<std::size_t>(id[0] - 'a')]);
    band.index_pairs();
    return band;
  };
  const wmfc::MetricBand last = per_pair(wmfc::BandStatistic::kLast);
  EXPECT_EQ(last.scores, (std::vector<double>{2.0, 4.0, 6.0}));  // the whole trajectories'
  const auto eta = [](const wmfc::MetricBand& b, std::int64_t t) {
    return b.threshold_at(t, 0.5, QuantileMethod::kConformal).eta;
  };
  // Pair 0: {0, 3, 5}; pair 1: {1, 3, 4}; pair 2: {2, 4, 6} (b has ended at 4); later the same.
  EXPECT_EQ(eta(last, 0), 3.0);
  EXPECT_EQ(eta(last, 1), 3.0);
  EXPECT_EQ(eta(last, 2), 4.0);
  EXPECT_EQ(eta(last, 7), 4.0);
  EXPECT_EQ(eta(last, 7), last.threshold(0.5, QuantileMethod::kConformal).eta);
  EXPECT_DOUBLE_EQ(last.p_value_at(0, 4.0, 4.0), 2.0 / 4.0);  // (1 + #{5})/4
  EXPECT_DOUBLE_EQ(last.p_value_at(1, 4.0, 4.0), 2.0 / 4.0);  // (1 + #{4})/4
  EXPECT_DOUBLE_EQ(last.p_value_at(2, 4.0, 4.0), 3.0 / 4.0);  // (1 + #{4, 6})/4
  EXPECT_DOUBLE_EQ(last.p_value_at(2, 4.0, 4.0), last.p_value(4.0, 4.0));

  // The running maxima: pair 0 {0, 3, 5}, pair 1 {3, 4, 5}, pair 2 {4, 5, 6}.
  const wmfc::MetricBand extremes = per_pair(wmfc::BandStatistic::kExtremes);
  EXPECT_EQ(extremes.scores, (std::vector<double>{4.0, 5.0, 6.0}));
  EXPECT_EQ(eta(extremes, 0), 3.0);
  EXPECT_EQ(eta(extremes, 1), 4.0);
  EXPECT_EQ(eta(extremes, 2), 5.0);
  EXPECT_DOUBLE_EQ(extremes.p_value_at(1, 4.5, 4.5), 2.0 / 4.0);  // (1 + #{5})/4

  // Two-sided under `last`: the minima at pair t are the same values, each tail at level
  // (1 + 0.5)/2 = 0.75, rank ⌈4·0.75⌉ = 3 of 3: pair 0 {0, 3, 5} → η = 5, η_lo = 0.
  wmfc::MetricBand two_sided = last;
  two_sided.test = wmfc::ScoreTest::kTwoSided;
  two_sided.minima = two_sided.scores;
  two_sided.minima_videos = two_sided.videos;
  two_sided.index_pairs();
  EXPECT_EQ(two_sided.threshold_at(0, 0.5, QuantileMethod::kConformal).eta, 5.0);
  EXPECT_EQ(two_sided.lower_threshold_at(0, 0.5, QuantileMethod::kConformal).eta, 0.0);
  EXPECT_EQ(two_sided.lower_threshold_at(2, 0.5, QuantileMethod::kConformal).eta, 2.0);
  // p = min(1, 2 · min((1 + #{≥ 4})/4, (1 + #{≤ 4})/4)) at pair 0: 2 · 2/4 = 1; at pair 2
  // {2, 4, 6}, a value of 1: 2 · (1 + 0)/4 = 0.5 from the lower tail.
  EXPECT_DOUBLE_EQ(two_sided.p_value_at(0, 4.0, 4.0), 1.0);
  EXPECT_DOUBLE_EQ(two_sided.p_value_at(2, 1.0, 1.0), 0.5);

  // A band of the whole trajectory ignores the pair.
  wmfc::MetricBand whole = last;
  whole.reference = wmfc::BandReference::kTrajectory;
  EXPECT_EQ(eta(whole, 0), whole.threshold(0.5, QuantileMethod::kConformal).eta);
  EXPECT_EQ(whole.p_value_at(0, 4.0, 4.0), whole.p_value(4.0, 4.0));

  // A trajectory that does not end in its video's score, or a missing one, is refused.
  wmfc::MetricBand edited = last;
  edited.trajectories[0].back() = 2.5;
  EXPECT_EQ(error_of([&] { edited.index_pairs(); }),
            "frame_stats: video a's trajectory does not end in its score 2 (its statistic is 2.5)");
  edited.trajectories.pop_back();
  EXPECT_EQ(error_of([&] { edited.index_pairs(); }),
            "frame_stats: a per-pair band needs one banded trajectory per calibration video, got 2 "
            "for 3 videos");

  // Round trip: the trajectories are stored and indexed again when read; the file of version 5
  // holds whole-trajectory bands; an unknown reference is refused, naming the key.
  TempDir dir;
  Bands b = sample_bands();
  b.success.metrics["frame_stats"] = last;
  const fs::path file = dir.path / "bands.json";
  wmfc::write_bands(b, file);
  const Bands back = wmfc::read_bands(file);
  const wmfc::MetricBand& read = back.band(VideoClass::kSuccess, "frame_stats");
  EXPECT_EQ(read.reference, wmfc::BandReference::kPair);
  EXPECT_EQ(read.trajectories, last.trajectories);
  EXPECT_EQ(eta(read, 1), 3.0);
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "mahalanobis").reference,
            wmfc::BandReference::kTrajectory);
  json doc = json::parse(wmfc::read_text(file));
  json& node = doc["models"]["success"]["metrics"]["frame_stats"];
  EXPECT_EQ(node["reference"], "pair");
  node["trajectories"][0] = json::array({5.0, 1.0});
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.frame_stats.trajectories: frame_stats: video a's "
                "trajectory does not end in its score 2 (its statistic is 1)");
  node["reference"] = "time";
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(error_of([&] { wmfc::read_bands(file); }),
            file.string() +
                ": models.success.metrics.frame_stats.reference: must be trajectory|pair");
  node["reference"] = "pair";
  doc["format_version"] = 5;  // before band references: the whole trajectory
  wmfc::atomic_write_text(file, doc.dump());
  EXPECT_EQ(wmfc::read_bands(file).band(VideoClass::kSuccess, "frame_stats").reference,
            wmfc::BandReference::kTrajectory);
}

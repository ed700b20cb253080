#include "calibration/statistics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include "core/artifacts.h"
#include "core/errors.h"
#include "tests/calibration/test_helpers.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::LatentStatistics;
using wmfc::LatentStatsOptions;
using wmfc::PcaSolver;
using wmfc::testing::error_of;
using wmfc::testing::TempDir;

namespace {

const json& golden() {
  static const json g =
      json::parse(wmfc::read_text(fs::path(WMFC_SOURCE_DIR) / "tests/calibration/golden.json"));
  return g;
}

torch::Tensor matrix(const json& rows) {
  const auto n = static_cast<std::int64_t>(rows.size());
  const auto d = static_cast<std::int64_t>(rows.at(0).size());
  torch::Tensor t = torch::empty({n, d}, torch::kFloat64);
  auto a = t.accessor<double, 2>();
  for (std::int64_t i = 0; i < n; ++i) {
    for (std::int64_t j = 0; j < d; ++j)
      a[i][j] = rows.at(i).at(j).get<double>();
  }
  return t;
}

std::vector<double> values(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kFloat64).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

void expect_close(const std::vector<double>& got, const json& want, double rel,
                  const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const double w = want.at(i).get<double>();
    EXPECT_NEAR(got[i], w, rel * std::max(1.0, std::fabs(w))) << what << "[" << i << "]";
  }
}

fs::path temp_file(const std::string& name) {
  static const TempDir dir("wmfc-stats");
  return dir.path / name;
}

}  // namespace

// sklearn.covariance.LedoitWolf(assume_centered=False): shrinkage, location and covariance.
TEST(LedoitWolf, MatchesScikitLearn) {
  for (const json& c : golden().at("ledoit_wolf")) {
    const std::string name = c.at("name");
    const auto fit = wmfc::ledoit_wolf(matrix(c.at("samples")));
    EXPECT_NEAR(fit.shrinkage, c.at("shrinkage").get<double>(), 1e-12) << name;
    expect_close(values(fit.location), c.at("location"), 1e-12, name + " location");
    json covariance = json::array();
    for (const json& row : c.at("covariance")) {
      for (const json& v : row)
        covariance.push_back(v);
    }
    expect_close(values(fit.covariance.flatten()), covariance, 1e-11, name + " covariance");
  }
}

// Full space (pca_dims: full): squared Mahalanobis equals LedoitWolf.mahalanobis; l2 and cosine
// to the mean equal NumPy's.
TEST(LatentStatistics, FullSpaceMatchesScikitLearn) {
  for (const json& c : golden().at("ledoit_wolf")) {
    const std::string name = c.at("name");
    const auto stats = LatentStatistics::fit(matrix(c.at("samples")), LatentStatsOptions{0});
    EXPECT_TRUE(stats.full());
    EXPECT_NEAR(stats.shrinkage(), c.at("shrinkage").get<double>(), 1e-12) << name;
    EXPECT_DOUBLE_EQ(stats.explained_variance(), 1.0);
    const torch::Tensor q = matrix(c.at("queries"));
    expect_close(values(stats.mahalanobis(q)), c.at("mahalanobis"), 1e-9, name + " mahalanobis");
    expect_close(values(stats.l2_to_mean(q)), c.at("l2_to_mean"), 1e-12, name + " l2");
    expect_close(values(stats.cosine_to_mean(q)), c.at("cosine_to_mean"), 1e-12, name + " cos");
  }
}

// PCA(3) then Ledoit–Wolf in the subspace = sklearn PCA + LedoitWolf (the float32 basis costs
// ~1e-7 relative).
// Both exact paths (XᵀX for N >= D, the Gram matrix XXᵀ for wide data) and the randomized one.
TEST(LatentStatistics, PcaSubspaceMatchesScikitLearn) {
  for (const char* name : {"pca_ledoit_wolf", "pca_ledoit_wolf_wide"}) {
    const json& c = golden().at(name);
    const torch::Tensor x = matrix(c.at("samples"));
    const torch::Tensor q = matrix(c.at("queries"));
    const std::int64_t k = c.at("pca_dims");
    for (PcaSolver solver : {PcaSolver::kExact, PcaSolver::kRandomized, PcaSolver::kAuto}) {
      SCOPED_TRACE(name);
      const auto stats = LatentStatistics::fit(x, LatentStatsOptions{k, solver, 11});
      EXPECT_FALSE(stats.full());
      EXPECT_EQ(stats.subspace_dims(), k);
      EXPECT_EQ(stats.dim(), x.size(1));
      EXPECT_EQ(stats.n_samples(), x.size(0));
      EXPECT_NEAR(stats.shrinkage(), c.at("shrinkage").get<double>(), 1e-6);
      EXPECT_NEAR(stats.explained_variance(), c.at("explained_variance").get<double>(), 1e-6);
      expect_close(values(stats.mahalanobis(q)), c.at("mahalanobis"), 1e-5, "pca mahalanobis");
      // The basis is orthonormal and already float32-representable.
      const torch::Tensor gram = stats.basis().t().matmul(stats.basis());
      EXPECT_TRUE(torch::allclose(gram, torch::eye(k, torch::kFloat64), 0, 1e-6));
      EXPECT_TRUE(
          torch::equal(stats.basis(), stats.basis().to(torch::kFloat32).to(torch::kFloat64)));
    }
  }
}

// SPE/Q = ‖(I − VVᵀ)(z − μ)‖² against NumPy on sklearn's PCA basis (tests/calibration/
// make_golden.py); the float32 basis costs ~1e-6 relative on these small residuals.
TEST(LatentStatistics, PcaResidualMatchesNumPy) {
  for (const char* name : {"pca_ledoit_wolf", "pca_ledoit_wolf_wide"}) {
    const json& c = golden().at(name);
    const torch::Tensor x = matrix(c.at("samples"));
    const torch::Tensor q = matrix(c.at("queries"));
    const std::int64_t k = c.at("pca_dims");
    for (PcaSolver solver : {PcaSolver::kExact, PcaSolver::kRandomized}) {
      SCOPED_TRACE(name);
      const auto stats = LatentStatistics::fit(x, LatentStatsOptions{k, solver, 11});
      expect_close(values(stats.pca_residual(q)), c.at("pca_residual"), 1e-4, "pca residual");
    }
  }
}

// Closed form: samples in the plane z = 1 spread along x and y, so the 2-dim PCA basis spans
// x and y and the residual of (a, b, c) is (c − 1)²; T² ignores c entirely.
TEST(LatentStatistics, PcaResidualIsTheDistanceToThePrincipalPlane) {
  std::vector<double> rows;
  for (int i = 0; i < 12; ++i) {
    rows.insert(rows.end(), {std::cos(0.5 * i) * (1 + i % 3), std::sin(0.5 * i) * 2.0, 1.0});
  }
  const torch::Tensor x = torch::tensor(rows, torch::kFloat64).reshape({12, 3});
  const auto stats = LatentStatistics::fit(x, LatentStatsOptions{2});
  const torch::Tensor q =
      torch::tensor({0.3, -0.2, 1.0, 0.3, -0.2, 3.0, 5.0, 4.0, -1.5}, torch::kFloat64)
          .reshape({3, 3});
  const auto spe = values(stats.pca_residual(q));
  EXPECT_NEAR(spe[0], 0.0, 1e-12);
  EXPECT_NEAR(spe[1], 4.0, 1e-9);   // (3 − 1)²
  EXPECT_NEAR(spe[2], 6.25, 1e-9);  // (−1.5 − 1)²
  const auto t2 = values(stats.mahalanobis(q));
  EXPECT_NEAR(t2[0], t2[1], 1e-9);  // the same point in the plane
  // Full space: no residual to score.
  const auto full = LatentStatistics::fit(x, LatentStatsOptions{0});
  EXPECT_EQ(error_of([&] { full.pca_residual(q); }),
            "latent statistics: pca_residual needs a PCA subspace, but these statistics span all "
            "3 dims; set calibration.pca_dims below 3");
}

TEST(LatentStatistics, ClampsPcaDimsToTheSampleRank) {
  torch::manual_seed(3);
  const auto stats = LatentStatistics::fit(torch::randn({6, 20}), LatentStatsOptions{16});
  EXPECT_EQ(stats.subspace_dims(), 5);
  EXPECT_NEAR(stats.explained_variance(), 1.0, 1e-6);  // 6 centred samples span 5 dims
}

TEST(LatentStatistics, MahalanobisOfTheMeanIsZeroAndGrowsAway) {
  torch::manual_seed(4);
  const torch::Tensor x = torch::randn({200, 8}, torch::kFloat64) * 2.0 + 1.0;
  const auto stats = LatentStatistics::fit(x, LatentStatsOptions{4});
  const torch::Tensor mean = x.mean(0);
  EXPECT_NEAR(stats.mahalanobis(mean).item<double>(), 0.0, 1e-20);
  EXPECT_NEAR(stats.l2_to_mean(mean).item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(stats.cosine_to_mean(mean).item<double>(), 0.0, 1e-12);
  const torch::Tensor far = mean + 10.0 * stats.basis().select(1, 0);
  EXPECT_GT(stats.mahalanobis(far).item<double>(),
            stats.mahalanobis(x.select(0, 0)).item<double>());
  // Accepts [B, C, h, w] latents, flattened per sample.
  EXPECT_EQ(stats.mahalanobis(x.slice(0, 0, 3).reshape({3, 2, 2, 2})).size(0), 3);
}

TEST(LatentStatistics, RejectsBadInput) {
  EXPECT_EQ(error_of([] {
              LatentStatistics::fit(torch::ones({1, 4}), {});
            }),
            "latent statistics: needs at least 2 samples, got 1");
  EXPECT_EQ(error_of([] {
              LatentStatistics::fit(torch::ones({5, 4}), LatentStatsOptions{0});
            }),
            "latent statistics: the shrunk covariance (4 dims, 5 samples, shrinkage 0) is not "
            "positive definite: are the samples all identical?");
  EXPECT_EQ(error_of([] {
              LatentStatistics::fit(torch::randn({30, 1100}), LatentStatsOptions{0});
            }),
            "pca_dims: full space keeps a D x D covariance; D = 1100 exceeds 1024, set pca_dims "
            "to at most 29");
  const auto stats = LatentStatistics::fit(torch::randn({30, 4}), LatentStatsOptions{0});
  EXPECT_EQ(error_of([&] {
              stats.mahalanobis(torch::zeros({2, 5}));
            }),
            "latent statistics: expected latents of 4 dims, got 5");
  EXPECT_EQ(error_of([] {
              torch::Tensor x = torch::randn({10, 3});
              x[2][1] = NAN;
              LatentStatistics::fit(x, {});
            }),
            "latent statistics: samples contain NaN or Inf");
}

TEST(LatentStatistics, SaveLoadRoundTripIsExact) {
  torch::manual_seed(5);
  const torch::Tensor x = torch::randn({50, 12});
  const torch::Tensor q = torch::randn({7, 12});
  for (std::int64_t k : {0, 5}) {
    const auto stats = LatentStatistics::fit(x, LatentStatsOptions{k});
    const fs::path file = temp_file("round-" + std::to_string(k) + ".stats");
    stats.save(file);
    const auto loaded = LatentStatistics::load(file);
    EXPECT_EQ(loaded.full(), stats.full());
    EXPECT_EQ(loaded.dim(), 12);
    EXPECT_EQ(loaded.subspace_dims(), k == 0 ? 12 : 5);
    EXPECT_EQ(loaded.n_samples(), 50);
    EXPECT_EQ(loaded.shrinkage(), stats.shrinkage());
    EXPECT_EQ(loaded.explained_variance(), stats.explained_variance());
    EXPECT_TRUE(torch::equal(loaded.mahalanobis(q), stats.mahalanobis(q)));
    EXPECT_TRUE(torch::equal(loaded.cosine_to_mean(q), stats.cosine_to_mean(q)));
    EXPECT_TRUE(torch::equal(loaded.l2_to_mean(q), stats.l2_to_mean(q)));
  }
}

TEST(LatentStatistics, LoadRefusesDamagedOrNewerFiles) {
  const auto stats = LatentStatistics::fit(torch::randn({20, 6}), LatentStatsOptions{3});
  const fs::path file = temp_file("damaged.stats");
  stats.save(file);
  std::string bytes = wmfc::read_text(file);

  wmfc::atomic_write_text(file, bytes.substr(0, bytes.size() - 9));
  EXPECT_EQ(error_of([&] { LatentStatistics::load(file); }),
            file.string() + ": statistics file is truncated");

  std::string newer = bytes;
  newer[8] = 3;  // the u32 format version after the 8-byte magic
  wmfc::atomic_write_text(file, newer);
  EXPECT_EQ(error_of([&] { LatentStatistics::load(file); }),
            file.string() + ": statistics format version 3 is newer than this wmfc reads (2)");

  std::string bad_bank = bytes;
  bad_bank[bad_bank.size() - 16] = 5;  // 5 neighbours of a bank of 0 rows
  wmfc::atomic_write_text(file, bad_bank);
  EXPECT_EQ(error_of([&] { LatentStatistics::load(file); }),
            file.string() + ": invalid kNN bank: 5 neighbours of 0 rows");

  wmfc::atomic_write_text(file, "not statistics at all");
  EXPECT_EQ(error_of([&] { LatentStatistics::load(file); }),
            file.string() + ": not a wmfc statistics file");
}

// Version 1 files (before the kNN bank) still load, without a bank.
TEST(LatentStatistics, LoadsVersionOneFilesWithoutABank) {
  torch::manual_seed(9);
  const auto stats = LatentStatistics::fit(torch::randn({20, 6}), LatentStatsOptions{3});
  const fs::path file = temp_file("version1.stats");
  stats.save(file);
  std::string bytes = wmfc::read_text(file);
  bytes.resize(bytes.size() - 16);  // version 2 appends the neighbours and the bank's rows
  bytes[8] = 1;
  wmfc::atomic_write_text(file, bytes);
  const auto loaded = LatentStatistics::load(file);
  EXPECT_EQ(loaded.neighbours(), 0);
  const torch::Tensor q = torch::randn({3, 6});
  EXPECT_TRUE(torch::equal(loaded.mahalanobis(q), stats.mahalanobis(q)));
  EXPECT_EQ(error_of([&] { loaded.knn_distance(q); }),
            "latent statistics: the kNN distance needs statistics fitted with a bank");
}

// The kNN distance = sklearn PCA, then NearestNeighbors' distance to the k-th neighbour, in the
// subspace (and in the full space, centred); a video of the bank left out = NearestNeighbors
// fitted on the other videos' rows (tests/calibration/make_golden.py). The float32 bank costs
// ~1e-7 relative.
TEST(LatentStatistics, KnnDistanceMatchesScikitLearn) {
  for (const json& c : golden().at("knn_distance")) {
    SCOPED_TRACE(c.at("name").get<std::string>());
    const torch::Tensor x = matrix(c.at("samples"));
    const std::vector<std::int64_t> rows = c.at("video_rows");
    LatentStatsOptions options{c.at("pca_dims").get<std::int64_t>(), PcaSolver::kExact};
    options.neighbours = c.at("neighbours");
    const auto stats = LatentStatistics::fit(x, options, rows);
    EXPECT_EQ(stats.neighbours(), options.neighbours);
    EXPECT_EQ(stats.bank_videos(), static_cast<std::int64_t>(rows.size()));
    expect_close(values(stats.knn_distance(matrix(c.at("queries")))), c.at("knn_distance"), 1e-5,
                 "knn distance");
    std::int64_t first = 0;
    for (std::size_t v = 0; v < rows.size(); ++v) {
      const torch::Tensor own = x.slice(0, first, first + rows[v]);
      expect_close(values(stats.knn_distance(own, static_cast<std::int64_t>(v))),
                   c.at("leave_out").at(v), 1e-5, "left out video " + std::to_string(v));
      first += rows[v];
    }
  }
}

// A bank sample is at distance 0 from itself, so with k = 1 the bank's own rows score 0 unless
// their video is left out; the bank survives a save and load bit for bit.
TEST(LatentStatistics, KnnBankRoundTripAndSelfDistance) {
  torch::manual_seed(3);
  const torch::Tensor x = torch::randn({30, 8});
  LatentStatsOptions options{4};
  options.neighbours = 1;
  const auto stats = LatentStatistics::fit(x, options, {10, 10, 10});
  const torch::Tensor own = x.slice(0, 10, 20);
  EXPECT_TRUE(
      torch::allclose(stats.knn_distance(own), torch::zeros({10}, torch::kFloat64), 0, 1e-5));
  EXPECT_TRUE((stats.knn_distance(own, 1) > 1e-3).all().item<bool>());
  // Another video left out: the rows' own samples are still there.
  EXPECT_TRUE(
      torch::allclose(stats.knn_distance(own, 0), torch::zeros({10}, torch::kFloat64), 0, 1e-5));
  // Leaving candidates out can only move the nearest one away.
  const torch::Tensor far = torch::randn({6, 8});
  for (std::int64_t v = 0; v < 3; ++v)
    EXPECT_TRUE((stats.knn_distance(far, v) >= stats.knn_distance(far)).all().item<bool>()) << v;
  const fs::path file = temp_file("bank.stats");
  stats.save(file);
  const auto loaded = LatentStatistics::load(file);
  EXPECT_EQ(loaded.neighbours(), 1);
  EXPECT_EQ(loaded.bank_videos(), 3);
  const torch::Tensor q = torch::randn({5, 8});
  EXPECT_TRUE(torch::equal(loaded.knn_distance(q), stats.knn_distance(q)));
  EXPECT_TRUE(torch::equal(loaded.knn_distance(own, 1), stats.knn_distance(own, 1)));
}

TEST(LatentStatistics, KnnBankRefusesTooFewNeighbours) {
  LatentStatsOptions options{0};
  options.neighbours = 41;
  EXPECT_EQ(error_of([&] {
              LatentStatistics::fit(torch::randn({40, 3}), options, {10, 30});
            }),
            "kNN distance: 41 neighbours asked, but the statistics split gives 40 latents; set "
            "calibration.knn_neighbours to at most 40");
  options.neighbours = 2;
  EXPECT_EQ(error_of([&] {
              LatentStatistics::fit(torch::randn({40, 3}), options, {10, 20});
            }),
            "latent statistics: the videos' rows add up to 30, not the 40 samples");
  // Video 1's 30 latents left out leave 10, fewer than 12 neighbours.
  options.neighbours = 12;
  const auto stats = LatentStatistics::fit(torch::randn({40, 3}), options, {10, 30});
  EXPECT_EQ(stats.knn_distance(torch::randn({2, 3}), 0).size(0), 2);
  EXPECT_EQ(error_of([&] {
              stats.knn_distance(torch::randn({2, 3}), 1);
            }),
            "kNN distance: video 1 of the statistics split, scored with its own latents left out "
            "of the bank, leaves 10 latents of other videos, fewer than the 12 neighbours asked; "
            "set calibration.knn_neighbours to at most 10 or give the statistics split more "
            "videos");
}

// latent_std: population std over the causal window, averaged over dims (NumPy oracle).
TEST(LatentStd, MatchesNumPy) {
  const json& c = golden().at("latent_std");
  const json& z = c.at("latents");  // [7, 2, 2, 3]
  torch::Tensor t = torch::empty({7, 2, 2, 3}, torch::kFloat64);
  auto a = t.accessor<double, 4>();
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k)
        for (int l = 0; l < 3; ++l)
          a[i][j][k][l] = z[i][j][k][l].get<double>();
  const auto scores = wmfc::latent_std_scores(t, c.at("window").get<std::int64_t>());
  expect_close(scores, c.at("scores"), 1e-12, "latent_std");
}

TEST(LatentStd, HandComputedWindow) {
  // One dim: z = 0, 2, 4, 4; w = 2 → pairs see {0,2}, {2,4}, {4,4} → std 1, 1, 0.
  const torch::Tensor z = torch::tensor({0.0, 2.0, 4.0, 4.0}).reshape({4, 1});
  EXPECT_EQ(wmfc::latent_std_scores(z, 2), (std::vector<double>{1.0, 1.0, 0.0}));
  // w = 8 > T: pair 0 sees {0,2}, pair 1 {0,2,4} (std sqrt(8/3)), pair 2 {0,2,4,4}.
  const auto wide = wmfc::latent_std_scores(z, 8);
  EXPECT_DOUBLE_EQ(wide[0], 1.0);
  EXPECT_DOUBLE_EQ(wide[1], std::sqrt(8.0 / 3.0));
  EXPECT_DOUBLE_EQ(wide[2], std::sqrt(2.75));
  EXPECT_EQ(error_of([&] { wmfc::latent_std_scores(z, 1); }),
            "latent_std window must be >= 2 frames, got 1");
}

// calibration.latent_stats_tail and frame_stats_tail: the rows a class's statistics are fitted on.
TEST(LatentStatistics, LastRowsKeepsTheTail) {
  const torch::Tensor samples = torch::arange(5 * 7, torch::kFloat64).view({5, 7});
  const torch::Tensor tail = wmfc::last_rows(samples, 2);
  ASSERT_EQ(tail.sizes(), (std::vector<std::int64_t>{2, 7}));
  EXPECT_TRUE(torch::equal(tail, samples.slice(0, 3)));
  EXPECT_DOUBLE_EQ(tail[0][0].item<double>(), 3.0 * 7);  // row 3 first
  // 0 keeps every row, and so does a tail at least as long as the video.
  EXPECT_TRUE(torch::equal(wmfc::last_rows(samples, 0), samples));
  EXPECT_TRUE(torch::equal(wmfc::last_rows(samples, 5), samples));
  EXPECT_TRUE(torch::equal(wmfc::last_rows(samples, 9), samples));
}

// Tables from the hand-made tests/eval/data/per_video_small.csv: 3 success (s1-s3), 2 failure
// (f1, f2) and 3 OOD (o1-o3) videos × {latent_pred_error, mahalanobis} × q ∈ {0.9, 0.95}.
// Every expected number below is worked out by hand from that file.
#include "eval/tables.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/report.h"
#include "tests/calibration/test_helpers.h"
#include "tests/eval/model_classes.h"
#include "tests/eval/per_video_small.h"

namespace fs = std::filesystem;
using wmfc::ClassReadout;
using wmfc::EvalReport;
using wmfc::TableOptions;
using wmfc::VideoClass;
using wmfc::testing::error_of;
using wmfc::testing::kF;
using wmfc::testing::kPerVideoSmallCsv;
using wmfc::testing::kS;

namespace {

EvalReport report(ClassReadout readout, std::optional<double> detection_q = std::nullopt) {
  return wmfc::tables_from_per_video_csv(kPerVideoSmallCsv, TableOptions{readout, detection_q, {}});
}

void expect_rate(const wmfc::Rate& r, std::int64_t hits, std::int64_t total, const char* what) {
  EXPECT_EQ(r.hits, hits) << what;
  EXPECT_EQ(r.total, total) << what;
}

void expect_mean_se(const wmfc::MeanSe& m, double mean, double se, std::int64_t count,
                    std::int64_t total, const char* what) {
  EXPECT_EQ(m.count, count) << what;
  EXPECT_EQ(m.total, total) << what;
  if (std::isnan(mean)) {
    EXPECT_TRUE(std::isnan(m.mean)) << what;
  } else {
    EXPECT_NEAR(m.mean, mean, 1e-12) << what;
  }
  if (std::isnan(se)) {
    EXPECT_TRUE(std::isnan(m.se)) << what;
  } else {
    EXPECT_NEAR(m.se, se, 1e-12) << what;
  }
}

}  // namespace

TEST(Tables, ShapeAndCounts) {
  const EvalReport r = report(ClassReadout::kAtDetection);
  EXPECT_EQ(r.quantiles, (std::vector<double>{0.9, 0.95}));
  EXPECT_EQ(r.metrics, (std::vector<std::string>{"latent_pred_error", "mahalanobis"}));
  EXPECT_EQ(r.videos.at(kS), 3);
  EXPECT_EQ(r.videos.at(kF), 2);
  EXPECT_EQ(r.videos.at(VideoClass::kOod), 3);
  ASSERT_EQ(r.accuracy.size(), 2u);
  ASSERT_EQ(r.accuracy[0].rows.size(), 2u);
  EXPECT_EQ(r.detection.quantile, 0.95);  // the paper's level, evaluated here
}

TEST(Tables, AccuracyAtQ90ReadAtDetection) {
  const EvalReport r = report(ClassReadout::kAtDetection);
  const auto& lpe = r.accuracy[0].rows[0];
  EXPECT_EQ(lpe.metric, "latent_pred_error");
  expect_rate(lpe.ood_by[kS], 3, 3, "OOD (Succ)");  // o1, o2, o3 exceed η_s = 1
  expect_rate(lpe.ood_by[kF], 2, 3, "OOD (Fail)");  // o1, o3 exceed η_f = 2
  expect_rate(lpe.ood_total, 1, 3, "OOD (Total)");  // only o1 fires both on one pair
  expect_rate(lpe.class_total[kF], 2, 2, "Fail (Total)");
  expect_rate(lpe.class_total[kS], 3, 3, "Succ (Total)");  // s3 is read at k̂ = its D_f time
  EXPECT_EQ(lpe.undecided, 2);                             // s2, f2
  EXPECT_NEAR(lpe.ood_by[kF].percent(), 66.666666666666671, 1e-9);
  EXPECT_NEAR(lpe.ood_total.percent(), 33.333333333333336, 1e-9);
  const auto& mah = r.accuracy[0].rows[1];
  for (const auto* rate : {&mah.ood_by[kS], &mah.ood_by[kF], &mah.ood_total, &mah.class_total[kF],
                           &mah.class_total[kS]}) {
    EXPECT_EQ(rate->percent(), 100.0);
  }
  EXPECT_EQ(mah.undecided, 0);
}

TEST(Tables, AccuracyAtQ90ReadOnTheWholeTrajectory) {
  const EvalReport r = report(ClassReadout::kAtEnd);
  const auto& lpe = r.accuracy[0].rows[0];
  expect_rate(lpe.ood_total, 2, 3, "OOD (Total)");  // o1, o3
  expect_rate(lpe.class_total[kF], 2, 2, "Fail (Total)");
  expect_rate(lpe.class_total[kS], 2, 3, "Succ (Total)");  // s3 is OOD on the whole trajectory
}

// q = 0.95: η_f = +inf (too few failure calibration videos), so D_f never fires and most
// videos land in (0,0), resolved by p-values (s3 is a p-value tie → success).
TEST(Tables, AccuracyAtQ95WithAnInfiniteThreshold) {
  const EvalReport r = report(ClassReadout::kAtDetection);
  const auto& lpe = r.accuracy[1].rows[0];
  expect_rate(lpe.ood_by[kS], 2, 3, "OOD (Succ)");
  expect_rate(lpe.ood_by[kF], 0, 3, "OOD (Fail)");
  expect_rate(lpe.ood_total, 0, 3, "OOD (Total)");
  expect_rate(lpe.class_total[kF], 2, 2, "Fail (Total)");
  expect_rate(lpe.class_total[kS], 3, 3, "Succ (Total)");
  EXPECT_EQ(lpe.undecided, 6);  // s1, s2, s3, f1, f2, o2
}

TEST(Tables, DetectionTimesAtQ90) {
  const EvalReport r = report(ClassReadout::kAtDetection, 0.9);
  const auto& lpe = r.detection.rows[0];
  // OOD by the success model: o1 1.0−2.0, o2 3.0−2.0, o3 1.5−2.5 = {−1, 1, −1}.
  expect_mean_se(lpe.ood_by[kS], -1.0 / 3.0, 2.0 / 3.0, 3, 3, "OOD (Succ)");
  // OOD by the failure model: o1 1.0−2.0, o3 4.0−2.5 = {−1, 1.5}.
  expect_mean_se(lpe.ood_by[kF], 0.25, 1.25, 2, 3, "OOD (Fail)");
  // Success videos by the failure model: s1 2−4, s3 3−4 = {−2, −1}.
  expect_mean_se(lpe.other_by[kF], -1.5, 0.5, 2, 3, "Success (Fail)");
  // Failure videos by the success model: f1 2.5−3 only; one value has no standard error.
  expect_mean_se(lpe.other_by[kS], -0.5, NAN, 1, 2, "Failure (Succ)");
}

TEST(Tables, DetectionTimesAtQ95) {
  const EvalReport r = report(ClassReadout::kAtDetection);
  const auto& lpe = r.detection.rows[0];
  expect_mean_se(lpe.ood_by[kS], -0.65, 0.15, 2, 3, "OOD (Succ)");  // {−0.8, −0.5}
  expect_mean_se(lpe.ood_by[kF], NAN, NAN, 0, 3, "OOD (Fail)");
  expect_mean_se(lpe.other_by[kF], NAN, NAN, 0, 3, "Success (Fail)");
  expect_mean_se(lpe.other_by[kS], NAN, NAN, 0, 2, "Failure (Succ)");
  const auto& mah = r.detection.rows[1];
  // {0.5−2, 0.5−2, 0.5−2.5}: mean −5/3, sample std sqrt(1/12), se = sqrt(1/12)/sqrt(3) = 1/6.
  expect_mean_se(mah.ood_by[kS], -5.0 / 3.0, 1.0 / 6.0, 3, 3, "OOD (Succ)");
  expect_mean_se(mah.ood_by[kF], -5.0 / 3.0, 1.0 / 6.0, 3, 3, "OOD (Fail)");
  expect_mean_se(mah.other_by[kF], -3.0, 0.0, 3, 3, "Success (Fail)");
  expect_mean_se(mah.other_by[kS], -2.5, 0.0, 2, 2, "Failure (Succ)");
}

TEST(Tables, AurocPerMetricAndModel) {
  const EvalReport r = report(ClassReadout::kAtDetection);
  const auto& lpe = r.auroc[0];
  EXPECT_DOUBLE_EQ(lpe.classes[kS].vs_ood, 1.0);
  EXPECT_DOUBLE_EQ(lpe.classes[kS].vs_other, 5.0 / 6.0);  // f2's 0.9 is below s3's 1.2
  EXPECT_DOUBLE_EQ(lpe.classes[kS].vs_rest, 14.0 / 15.0);
  EXPECT_DOUBLE_EQ(lpe.classes[kF].vs_ood, 1.0);
  EXPECT_DOUBLE_EQ(lpe.classes[kF].vs_other, 1.0);
  EXPECT_DOUBLE_EQ(lpe.classes[kF].vs_rest, 1.0);
  EXPECT_DOUBLE_EQ(r.auroc[1].classes[kS].vs_rest, 1.0);
}

TEST(Tables, CoverageAgainstTheConformalBand) {
  const EvalReport r = report(ClassReadout::kAtDetection);
  const auto& q90 = r.coverage[0].rows[0];  // latent_pred_error, n_s = 10, n_f = 8
  EXPECT_EQ(q90.classes[kS].covered, 2);    // s3 exceeds η_s
  EXPECT_EQ(q90.classes[kS].total, 3);
  EXPECT_DOUBLE_EQ(q90.classes[kS].band_low, 0.9);
  EXPECT_DOUBLE_EQ(q90.classes[kS].band_high, 0.9 + 1.0 / 11.0);
  EXPECT_FALSE(q90.classes[kS].inside());
  EXPECT_EQ(q90.classes[kF].covered, 2);
  EXPECT_DOUBLE_EQ(q90.classes[kF].band_high, 0.9 + 1.0 / 9.0);
  EXPECT_TRUE(q90.classes[kF].inside());
  const auto& q95 = r.coverage[1].rows[0];
  EXPECT_DOUBLE_EQ(q95.classes[kS].coverage(), 1.0);
  EXPECT_TRUE(q95.classes[kS].inside());
}

// sklearn.metrics.roc_auc_score golden values (tests/calibration/make_golden.py), ties included.
TEST(Auroc, MatchesScikitLearn) {
  const auto golden = nlohmann::json::parse(
      wmfc::read_text(fs::path(WMFC_SOURCE_DIR) / "tests/calibration/golden.json"));
  for (const auto& c : golden.at("auroc")) {
    EXPECT_NEAR(wmfc::auroc(c.at("negatives").get<std::vector<double>>(),
                            c.at("positives").get<std::vector<double>>()),
                c.at("auroc").get<double>(), 1e-12)
        << c.at("name");
  }
  EXPECT_DOUBLE_EQ(wmfc::auroc({1, 2}, {1, 2}), 0.5);
  EXPECT_DOUBLE_EQ(wmfc::auroc({3}, {1, 2}), 0.0);
  EXPECT_TRUE(std::isnan(wmfc::auroc({}, {1})));
}

TEST(Tables, RejectInconsistentRows) {
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  const TableOptions options;
  auto duplicated = rows;
  duplicated.push_back(rows[0]);
  EXPECT_EQ(error_of([&] { wmfc::build_report(duplicated, options); }),
            "per-video results: video 's1', metric 'latent_pred_error', q=0.9 appears twice");
  auto missing = rows;
  missing.pop_back();
  EXPECT_EQ(error_of([&] { wmfc::build_report(missing, options); }),
            "per-video results: metric 'mahalanobis' at q=0.95 covers 7 videos, metric "
            "'latent_pred_error' at q=0.9 covers 8; every table needs the same videos");
  auto fired = rows;
  fired[0].classes[kF].fired_s = NAN;
  EXPECT_EQ(error_of([&] { wmfc::build_report(fired, options); }),
            "per-video results: video 's1', metric 'latent_pred_error', q=0.9: a detector's "
            "firing time must be given exactly when its score exceeds its threshold");
  EXPECT_EQ(error_of([&] {
              wmfc::build_report(rows, TableOptions{ClassReadout::kAtEnd, 0.99, {}});
            }),
            "per-video results: detection-time table at q=0.99 requested, but only q = 0.9, "
            "0.95 were evaluated");
}

// Under the paper's empirical rule the detectors use η = s_(⌈nq⌉); the coverage table still
// measures the conformal η = s_(⌈(n+1)q⌉), recorded beside it.
TEST(Tables, CoverageUsesTheConformalThresholds) {
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  for (auto& r : rows) {
    r.method = wmfc::QuantileMethod::kEmpirical;
    // A conformal η_s above s3's trajectory score 1.2 (the decision's η_s = 1 stays).
    if (r.metric == "latent_pred_error" && r.quantile == 0.9) r.classes[kS].eta_conformal = 1.5;
  }
  const EvalReport r = wmfc::build_report(rows, TableOptions{});
  EXPECT_EQ(r.method, wmfc::QuantileMethod::kEmpirical);
  const auto& cov = r.coverage[0].rows[0];
  EXPECT_EQ(cov.classes[kS].covered, 3);  // s1, s2, s3 all <= 1.5
  EXPECT_EQ(cov.classes[kS].total, 3);
  EXPECT_EQ(cov.classes[kF].covered, 2);  // f1 1.5, f2 0.9 <= η_f = 2
  // The accuracy table still reads the detectors: s3 exceeds η_s = 1 (OOD on the whole run).
  const EvalReport at_end = wmfc::build_report(rows, TableOptions{ClassReadout::kAtEnd, {}, {}});
  expect_rate(at_end.accuracy[0].rows[0].class_total[kS], 2, 3, "Succ (Total)");
}

TEST(Tables, RejectRowsOfTwoRules) {
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  rows[5].method = wmfc::QuantileMethod::kEmpirical;
  EXPECT_EQ(error_of([&] { wmfc::build_report(rows, TableOptions{}); }),
            "per-video results: video 'o1', metric 'latent_pred_error', q=0.9 uses the empirical "
            "threshold rule, video 's1', metric 'latent_pred_error', q=0.9 the conformal one; "
            "every table needs one rule");
}

// The detection-time table's level: the configured one when evaluated; with one level evaluated,
// that level; unset, 0.95 when evaluated, else the lowest.
TEST(Tables, DetectionQuantileChoice) {
  using wmfc::detection_quantile;
  const std::vector<double> paper = {0.9, 0.95, 1.0};
  EXPECT_EQ(detection_quantile(TableOptions{}, paper), 0.95);
  EXPECT_EQ(detection_quantile(TableOptions{}, {0.9, 1.0}), 0.9);
  EXPECT_EQ(detection_quantile(TableOptions{ClassReadout::kAtEnd, 1.0, {}}, paper), 1.0);
  EXPECT_EQ(detection_quantile(TableOptions{ClassReadout::kAtEnd, 0.95, {}}, {0.9}), 0.9);
  EXPECT_FALSE(detection_quantile(TableOptions{ClassReadout::kAtEnd, 0.95, {}}, {0.9, 1.0}));
  // From per_video.csv: one level there, the table is at that level whatever was asked.
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  rows.erase(
      std::remove_if(rows.begin(), rows.end(), [](const auto& r) { return r.quantile > 0.9; }),
      rows.end());
  const EvalReport r = wmfc::build_report(rows, TableOptions{ClassReadout::kAtEnd, 0.95, {}});
  EXPECT_EQ(r.detection.quantile, 0.9);
  ASSERT_EQ(r.detection.rows.size(), 2u);
}

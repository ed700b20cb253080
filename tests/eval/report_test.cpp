#include "eval/report.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/csv.h"
#include "eval/summary.h"
#include "tests/calibration/test_helpers.h"
#include "tests/eval/model_classes.h"
#include "tests/eval/per_video_small.h"

namespace fs = std::filesystem;
using nlohmann::json;
using wmfc::ReportTable;
using wmfc::TableFormat;
using wmfc::testing::error_of;
using wmfc::testing::kF;
using wmfc::testing::kPerVideoSmallCsv;
using wmfc::testing::kS;
using wmfc::testing::TempDir;

namespace {

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

wmfc::EvalReport small_report() {
  return wmfc::tables_from_per_video_csv(kPerVideoSmallCsv, wmfc::TableOptions{});
}

}  // namespace

TEST(Csv, FieldsQuoteAndNumbersRoundTrip) {
  EXPECT_EQ(wmfc::csv_field("plain"), "plain");
  EXPECT_EQ(wmfc::csv_field("a,b"), "\"a,b\"");
  EXPECT_EQ(wmfc::csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(wmfc::csv_number(0.1), "0.1");
  EXPECT_EQ(wmfc::csv_number(NAN), "");
  EXPECT_EQ(wmfc::csv_number(INFINITY), "inf");
  EXPECT_EQ(std::stod(wmfc::csv_number(1.0 / 3.0)), 1.0 / 3.0);
}

TEST(PerVideoCsv, RoundTripIsExact) {
  TempDir dir;
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  ASSERT_EQ(rows.size(), 32u);
  rows[0].scenario = "glare, strong \"sun\"";  // needs quoting
  rows[0].classes[kS].score = 1.0 / 3.0;
  rows[0].classes[kS].eta = 0.4;  // 1/3 < 0.4: D_s stays 0
  const fs::path file = dir.path / "per_video.csv";
  wmfc::write_per_video_csv(file, rows);
  const auto back = wmfc::read_per_video_csv(file);
  ASSERT_EQ(back.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto &a = rows[i], &b = back[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.video_class, b.video_class);
    EXPECT_EQ(a.scenario, b.scenario);
    EXPECT_EQ(a.metric, b.metric);
    EXPECT_EQ(a.quantile, b.quantile);
    EXPECT_EQ(a.method, b.method);
    EXPECT_EQ(a.pairs, b.pairs);
    for (auto [x, y] : {std::pair{a.fps, b.fps}, {a.onset_s, b.onset_s}, {a.k_hat_s, b.k_hat_s}})
      EXPECT_TRUE(same(x, y)) << i << ": " << x << " vs " << y;
    for (const auto c : wmfc::kModelClasses) {
      const auto &ac = a.classes[c], &bc = b.classes[c];
      EXPECT_EQ(ac.n, bc.n);
      for (auto [x, y] : {std::pair{ac.eta, bc.eta},
                          {ac.eta_conformal, bc.eta_conformal},
                          {ac.score, bc.score},
                          {ac.p, bc.p},
                          {ac.fired_s, bc.fired_s}}) {
        EXPECT_TRUE(same(x, y)) << i << " " << wmfc::to_string(c) << ": " << x << " vs " << y;
      }
    }
    EXPECT_EQ(a.k_hat_frame, b.k_hat_frame);
    EXPECT_EQ(a.decision_at_detection, b.decision_at_detection);
    EXPECT_EQ(a.decision_at_end, b.decision_at_end);
    EXPECT_EQ(a.undecided, b.undecided);
  }
  EXPECT_TRUE(std::isinf(back[8].classes[kF].eta));  // latent_pred_error at q = 0.95
  // The version-1 fixture decided with the conformal rule: its thresholds are the conformal ones.
  EXPECT_TRUE(std::isinf(back[8].classes[kF].eta_conformal));
  EXPECT_EQ(back[1].classes[kS].eta_conformal, back[1].classes[kS].eta);
  EXPECT_EQ(back[0].classes[kS].eta_conformal, 1.0);  // row 0's η_s was edited to 0.4 above
  EXPECT_EQ(wmfc::read_csv(file, "per_video", wmfc::kPerVideoFormatVersion).format_version, 3);
}

// A version-1 file under the empirical rule did not record the conformal thresholds: they read
// as NaN, and the coverage table leaves those cells empty instead of guessing.
TEST(PerVideoCsv, Version1EmpiricalRowsHaveNoConformalThresholds) {
  TempDir dir;
  std::string text = wmfc::read_text(kPerVideoSmallCsv);
  for (std::size_t at = text.find(",conformal,"); at != std::string::npos;
       at = text.find(",conformal,", at))
    text.replace(at, 11, ",empirical,");
  const fs::path file = dir.path / "per_video.csv";
  wmfc::atomic_write_text(file, text);
  const auto rows = wmfc::read_per_video_csv(file);
  EXPECT_EQ(rows[0].method, wmfc::QuantileMethod::kEmpirical);
  EXPECT_EQ(rows[0].classes[kS].eta, 1.0);
  EXPECT_TRUE(std::isnan(rows[0].classes[kS].eta_conformal));
  const auto report = wmfc::build_report(rows, wmfc::TableOptions{});
  EXPECT_EQ(report.method, wmfc::QuantileMethod::kEmpirical);
  EXPECT_EQ(report.coverage[0].rows[0].classes[kS].total, 0);
  EXPECT_NE(wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kMarkdown)
                .find("| Latent pred. error | –                     |"),
            std::string::npos)
      << wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kMarkdown);
}

TEST(PerVideoCsv, ReaderErrorsNameFileAndLine) {
  TempDir dir;
  const fs::path file = dir.path / "per_video.csv";
  std::string text = wmfc::read_text(kPerVideoSmallCsv);
  wmfc::atomic_write_text(file,
                          "# wmfc per_video format_version 4\n" + text.substr(text.find('\n') + 1));
  EXPECT_EQ(error_of([&] { wmfc::read_per_video_csv(file); }),
            file.string() + ": per_video format version 4 is newer than this wmfc reads (3)");
  wmfc::atomic_write_text(file, "# wmfc frame_scores format_version 1\nid\n");
  EXPECT_EQ(error_of([&] { wmfc::read_per_video_csv(file); }),
            file.string() + ": is a wmfc frame_scores file, expected per_video");
  std::string bad = text;
  bad.replace(bad.find(",0.5,3.0,"), 9, ",0.5x,3.0,");
  wmfc::atomic_write_text(file, bad);
  EXPECT_EQ(error_of([&] { wmfc::read_per_video_csv(file); }),
            file.string() + ":3: column 'score_success': expected a number, got '0.5x'");
  std::string ragged = text + "s9,success\n";
  wmfc::atomic_write_text(file, ragged);
  EXPECT_EQ(error_of([&] { wmfc::read_per_video_csv(file); }),
            file.string() + ":35: expected 24 fields, got 2");
  std::string klass = text;
  klass.replace(klass.find("s2,success"), 10, "s2,succes");
  wmfc::atomic_write_text(file, klass);
  EXPECT_EQ(error_of([&] { wmfc::read_per_video_csv(file); }),
            file.string() + ":4: column 'class': expected success|failure|ood, got 'succes'");
}

// The tables regenerate from per_video.csv alone: write → read → same tables.
TEST(Report, TablesRegenerateFromTheCsv) {
  TempDir dir;
  const auto report = small_report();
  wmfc::write_per_video_csv(dir.path / "per_video.csv",
                            wmfc::read_per_video_csv(kPerVideoSmallCsv));
  const auto again =
      wmfc::tables_from_per_video_csv(dir.path / "per_video.csv", wmfc::TableOptions{});
  for (auto t : {ReportTable::kAccuracy, ReportTable::kDetectionTimes, ReportTable::kAuroc,
                 ReportTable::kCoverage}) {
    EXPECT_EQ(wmfc::render_table(report, t, TableFormat::kJson),
              wmfc::render_table(again, t, TableFormat::kJson));
  }
}

TEST(Report, MarkdownTables) {
  const auto report = small_report();
  const std::string md = wmfc::render_table(report, ReportTable::kAccuracy, TableFormat::kMarkdown);
  EXPECT_NE(md.find("### Accuracy (%) at q = 0.90"), std::string::npos) << md;
  EXPECT_NE(md.find("| Metric             | OOD (Succ) | OOD (Fail) | OOD (Total) | Fail (Total) | "
                    "Succ (Total) | (0,0) |"),
            std::string::npos)
      << md;
  // OOD (Succ), Fail (Total) and Succ (Total) are 100 for both metrics: no metric is best
  // there, no bold.
  EXPECT_NE(md.find("| Latent pred. error | 100.00     | 66.67      | 33.33       | 100.00       | "
                    "100.00       | 2     |\n| Mahalanobis        | 100.00     | **100.00** | "
                    "**100.00**  | 100.00       | 100.00       | 0     |"),
            std::string::npos)
      << md;
  // q = 0.95: OOD (Fail) 0 against 100.
  EXPECT_NE(md.find("| Latent pred. error | 66.67      | 0.00       | 0.00        | 100.00       | "
                    "100.00       | 6     |\n| Mahalanobis        | **100.00** | **100.00** | "
                    "**100.00**  | 100.00       | 100.00       | 0     |"),
            std::string::npos)
      << md;
  const std::string times =
      wmfc::render_table(report, ReportTable::kDetectionTimes, TableFormat::kMarkdown);
  EXPECT_NE(times.find("| Latent pred. error | -0.650 ± 0.150 (2/3) | – "), std::string::npos)
      << times;
  EXPECT_NE(times.find("| Mahalanobis        | -1.667 ± 0.167 (3/3) | -1.667 ± 0.167 (3/3) | "
                       "-3.000 ± 0.000 (3/3) | -2.500 ± 0.000 (2/2) |"),
            std::string::npos)
      << times;
  const std::string all = wmfc::report_markdown(report);
  EXPECT_EQ(all.rfind("## wmfc evaluation: 3 success, 2 failure, 3 OOD test videos; class read at "
                      "the detection time k̂\n",
                      0),
            0u)
      << all;
  EXPECT_NE(all.find("(0,0) decisions (inside both bands, labelled by the larger conformal "
                     "p-value): 8 over all metrics and quantiles"),
            std::string::npos);
}

TEST(Report, LatexTablesUseBooktabs) {
  const auto report = small_report();
  const std::string tex = wmfc::render_table(report, ReportTable::kAccuracy, TableFormat::kLatex);
  EXPECT_NE(tex.find("\\begin{tabular}{@{}lccccc@{}}\n\\toprule\nMetric & OOD (Succ) & OOD (Fail) "
                     "& OOD (Total) & Fail (Total) & Succ (Total) \\\\\n\\midrule\n"),
            std::string::npos)
      << tex;
  EXPECT_NE(tex.find("Latent pred. error & 100.00 & 66.67 & 33.33 & 100.00 & 100.00 \\\\\n"
                     "Mahalanobis & 100.00 & \\textbf{100.00} & \\textbf{100.00} & 100.00 & "
                     "100.00 \\\\\n"),
            std::string::npos)
      << tex;
  EXPECT_NE(tex.find("\\caption{90\\% threshold}"), std::string::npos);
  EXPECT_NE(tex.find("\\caption{95\\% threshold}"), std::string::npos);
  EXPECT_NE(tex.find("\\bottomrule\n\\end{tabular}"), std::string::npos);
  const std::string times =
      wmfc::render_table(report, ReportTable::kDetectionTimes, TableFormat::kLatex);
  EXPECT_NE(times.find("Latent pred. error & $-0.650 \\pm 0.150$ (2) & -- & -- & -- \\\\"),
            std::string::npos)
      << times;
}

TEST(Report, CsvAndJsonCarryTheNumbers) {
  const auto report = small_report();
  TempDir dir;
  const fs::path csv = dir.path / "accuracy.csv";
  wmfc::atomic_write_text(csv,
                          wmfc::render_table(report, ReportTable::kAccuracy, TableFormat::kCsv));
  const auto doc = wmfc::read_csv(csv, "accuracy", wmfc::kTablesFormatVersion);
  ASSERT_EQ(doc.rows.size(), 4u);  // 2 quantiles × 2 metrics
  EXPECT_EQ(doc.rows[0][doc.column("metric")], "latent_pred_error");
  EXPECT_DOUBLE_EQ(doc.number(0, doc.column("ood_fail")), 200.0 / 3.0);
  EXPECT_EQ(doc.integer(0, doc.column("ood_total_hits")), 1);
  EXPECT_EQ(doc.integer(2, doc.column("undecided")), 6);

  const json times =
      json::parse(wmfc::render_table(report, ReportTable::kDetectionTimes, TableFormat::kJson));
  EXPECT_EQ(times["kind"], "wmfc-detection-times");
  EXPECT_EQ(times["quantile"], 0.95);
  EXPECT_DOUBLE_EQ(times["rows"][0]["ood_succ"]["mean"].get<double>(), -0.65);
  EXPECT_TRUE(times["rows"][0]["ood_fail"]["mean"].is_null());  // NaN → null
  const json auroc =
      json::parse(wmfc::render_table(report, ReportTable::kAuroc, TableFormat::kJson));
  EXPECT_DOUBLE_EQ(auroc["rows"][0]["success_vs_failure"].get<double>(), 5.0 / 6.0);
  const json coverage =
      json::parse(wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kJson));
  EXPECT_EQ(coverage["tables"][0]["rows"][0]["success"]["inside"], false);
}

TEST(Report, WritesEveryFile) {
  TempDir dir;
  const auto files = wmfc::write_report(small_report(), dir.path);
  EXPECT_EQ(files.size(), 17u);
  for (const char* name : {"accuracy.md", "accuracy.tex", "accuracy.csv", "accuracy.json",
                           "detection_times.md", "detection_times.tex", "detection_times.csv",
                           "detection_times.json", "auroc.md", "coverage.tex", "report.md"}) {
    EXPECT_TRUE(fs::exists(dir.path / name)) << name;
  }
}

TEST(FrameScoresCsv, OneRowPerPair) {
  TempDir dir;
  wmfc::ManifestEntry video;
  video.id = "o7";
  video.video_class = wmfc::VideoClass::kOod;
  std::vector<wmfc::FrameScoreRow> rows;
  wmfc::append_frame_scores(rows, video, "latent_std", wmfc::VideoClass::kFailure, {0.5, 0.25},
                            wmfc::PairTiming{5.0, 3});
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].frame, 6);
  EXPECT_DOUBLE_EQ(rows[1].seconds, 1.2);
  const fs::path file = dir.path / "frame_scores.csv";
  wmfc::write_frame_scores_csv(file, rows);
  EXPECT_EQ(wmfc::read_text(file),
            "# wmfc frame_scores format_version 1\nid,class,metric,model,pair,frame,time_s,score\n"
            "o7,ood,latent_std,failure,0,3,0.6,0.5\no7,ood,latent_std,failure,1,6,1.2,0.25\n");
}

// Every table names its threshold rule: accuracy and detection times the rows' decision rule,
// coverage always the conformal one.
TEST(Report, CaptionsNameTheThresholdRule) {
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);  // decided with the conformal rule
  for (auto& r : rows)
    r.method = wmfc::QuantileMethod::kEmpirical;  // as if decided with the paper's rule
  const auto report = wmfc::build_report(rows, wmfc::TableOptions{});
  const std::string empirical =
      "thresholds: η is the ⌈n·q⌉-th smallest of the n calibration scores (empirical quantile, "
      "the paper's rule; q = 1 gives the maximum)\n\n|";
  const std::string conformal =
      "thresholds: η is the ⌈(n+1)·q⌉-th smallest of the n calibration scores (finite-sample "
      "conformal; +∞ when that rank exceeds n)\n\n|";
  for (auto t : {ReportTable::kAccuracy, ReportTable::kDetectionTimes}) {
    const std::string md = wmfc::render_table(report, t, TableFormat::kMarkdown);
    EXPECT_NE(md.find(empirical), std::string::npos) << md;
    EXPECT_EQ(md.find(conformal), std::string::npos) << md;
    const std::string tex = wmfc::render_table(report, t, TableFormat::kLatex);
    EXPECT_NE(tex.find(" Thresholds: $\\eta$ is the $\\lceil nq \\rceil$-th smallest of the $n$ "
                       "calibration scores (empirical quantile, the paper's rule; $q = 1$ gives "
                       "the maximum).}"),
              std::string::npos)
        << tex;
    EXPECT_EQ(json::parse(wmfc::render_table(report, t, TableFormat::kJson))["rule"], "empirical");
  }
  const std::string coverage =
      wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kMarkdown);
  EXPECT_NE(coverage.find(conformal), std::string::npos) << coverage;
  EXPECT_NE(wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kLatex)
                .find(" Thresholds: $\\eta$ is the $\\lceil (n+1)q \\rceil$-th smallest"),
            std::string::npos);
  const json cov =
      json::parse(wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kJson));
  EXPECT_EQ(cov["rule"], "conformal");
  EXPECT_EQ(cov["rule_text"],
            "η is the ⌈(n+1)·q⌉-th smallest of the n calibration scores (finite-sample conformal; "
            "+∞ when that rank exceeds n)");

  TempDir dir;
  for (auto [t, kind] : {std::pair{ReportTable::kAccuracy, "accuracy"},
                         {ReportTable::kDetectionTimes, "detection_times"},
                         {ReportTable::kCoverage, "coverage"}}) {
    const fs::path file = dir.path / (std::string(kind) + ".csv");
    wmfc::atomic_write_text(file, wmfc::render_table(report, t, TableFormat::kCsv));
    const auto doc = wmfc::read_csv(file, kind, wmfc::kTablesFormatVersion);
    EXPECT_EQ(doc.rows[0][doc.column("rule")],
              t == ReportTable::kCoverage ? "conformal" : "empirical")
        << kind;
  }
}

// report.md lists the thresholds: the decision rule's and, beside them, the conformal ones.
TEST(Report, ThresholdsTableShowsBothRules) {
  auto rows = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  for (auto& r : rows)
    r.method = wmfc::QuantileMethod::kEmpirical;
  const auto report = wmfc::build_report(rows, wmfc::TableOptions{});
  ASSERT_EQ(report.thresholds.size(), 2u);
  EXPECT_EQ(report.thresholds[0].metric, "latent_pred_error");
  EXPECT_EQ(report.thresholds[0].n[kS], 10);
  EXPECT_EQ(report.thresholds[0].n[kF], 8);
  ASSERT_EQ(report.thresholds[0].cells.size(), 2u);
  EXPECT_EQ(report.thresholds[0].cells[1].quantile, 0.95);
  EXPECT_TRUE(std::isinf(report.thresholds[0].cells[1].classes[kF].eta_conformal));
  const std::string md = wmfc::report_markdown(report);
  EXPECT_NE(md.find("| Metric             | Model   | n   | η q=0.90 | CP η q=0.90 | η q=0.95 | "
                    "CP η q=0.95 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| Latent pred. error | failure | 8   | 2        | 2           | +∞       | "
                    "+∞          |"),
            std::string::npos)
      << md;
  // Under the conformal rule the two would be the same: one column per quantile.
  const std::string conformal = wmfc::report_markdown(small_report());
  EXPECT_NE(conformal.find("| Metric             | Model   | n   | η q=0.90 | η q=0.95 |"),
            std::string::npos)
      << conformal;
}

// No bold where nothing is best: a column of zeros (every detector silent) or of equal values.
TEST(Report, NoBoldInAColumnWithoutABestValue) {
  wmfc::EvalReport report = small_report();
  for (auto& row : report.accuracy[0].rows) {
    row.ood_by[kF] = {0, 3};       // 0.00 for both metrics
    row.class_total[kF] = {1, 2};  // 50.00 for both
  }
  const std::string md = wmfc::render_table(report, ReportTable::kAccuracy, TableFormat::kMarkdown);
  EXPECT_NE(md.find("| Latent pred. error | 100.00     | 0.00       | 33.33       | 50.00        | "
                    "100.00       | 2     |\n| Mahalanobis        | 100.00     | 0.00       | "
                    "**100.00**  | 50.00        | 100.00       | 0     |"),
            std::string::npos)
      << md;
  EXPECT_EQ(md.find("**0.00**"), std::string::npos) << md;
  EXPECT_EQ(md.find("**50.00**"), std::string::npos) << md;
}

// The verdict: the best metric at the lowest level by the mean of the three class accuracies,
// the baseline beside it, and where the files are.
TEST(Report, VerdictNamesTheBestMetricAndWhereTheFilesAre) {
  wmfc::EvalReport report = small_report();
  // At q = 0.9: latent_pred_error (33.33 + 100 + 100) / 3 = 77.78; mahalanobis 100.
  EXPECT_NEAR(wmfc::mean_class_accuracy(report.accuracy[0].rows[0]), 700.0 / 9.0, 1e-9);
  wmfc::Verdict v = wmfc::verdict_of(report);
  EXPECT_EQ(v.quantile, 0.9);
  EXPECT_EQ(v.best.metric, "mahalanobis");
  EXPECT_FALSE(v.baseline);
  // Equal means: fewer (0,0) decisions win; then table order.
  report.accuracy[0].rows[1].ood_total = {1, 3};  // mahalanobis now also 77.78, 0 undecided
  EXPECT_EQ(wmfc::verdict_of(report).best.metric, "mahalanobis");
  report.accuracy[0].rows[1].undecided = 2;
  EXPECT_EQ(wmfc::verdict_of(report).best.metric, "latent_pred_error");
  // The frame-statistics baseline is reported beside the best metric.
  report = small_report();
  report.accuracy[0].rows[1].metric = "frame_stats";
  v = wmfc::verdict_of(report);
  EXPECT_EQ(v.best.metric, "latent_pred_error");
  ASSERT_TRUE(v.baseline);
  const std::string text = wmfc::verdict_markdown(report, "/runs/x/eval");
  EXPECT_EQ(text,
            "## Verdict\n\nAt q = 0.90 (the lowest level evaluated; thresholds by the "
            "finite-sample conformal rule) the best metric by the mean of OOD (Total), Fail "
            "(Total) and Succ (Total) is **Latent pred. error**: OOD 33.33 %, Fail 100.00 %, Succ "
            "100.00 % (mean 77.78 %). Inside both of its bands ((0,0), labelled by the larger "
            "conformal p-value): 2 of 8 test videos.\n\nThe frame-statistics baseline (no world "
            "model) reaches OOD "
            "100.00 %, Fail 100.00 %, Succ 100.00 % (mean 100.00 %): no other metric beats "
            "it.\n\nTables: /runs/x/eval/report.md (all of them), /runs/x/eval/report.html (the "
            "same in a browser, with the score distributions and every test video's traces), and "
            "accuracy, "
            "detection_times, auroc and coverage as .md, .tex, .csv and .json in /runs/x/eval; "
            "per-video results in per_video.csv, per-pair scores in frame_scores.csv. Figures: "
            "scripts/plot_distributions.py and scripts/plot_detection_bands.py draw them from "
            "those files (./scripts/reproduce.sh does, into the same folder).\n");
  TempDir dir;
  wmfc::write_report(report, dir.path);
  const std::string md = wmfc::read_text(dir.path / "report.md");
  EXPECT_EQ(md.rfind("## Verdict"), md.rfind("## ")) << md;  // the last section
}

// verdict.json: the configured detector's row (not the best one), the baseline beside it, and
// the ceiling when a ceiling result is given; a detector the report lacks is an error.
TEST(Report, VerdictJsonReportsTheConfiguredDetector) {
  wmfc::EvalReport report = small_report();
  report.accuracy[0].rows[1].metric = "frame_stats";
  json v = wmfc::verdict_json(report, "latent_pred_error", "functional", std::nullopt);
  EXPECT_EQ(v["kind"], "wmfc-verdict");
  EXPECT_EQ(v["detector"], "latent_pred_error");
  EXPECT_EQ(v["band"], "functional");
  EXPECT_EQ(v["band_window"], 1);
  EXPECT_EQ(v["band_statistic"], "extremes");
  EXPECT_EQ(v["test"], "one_sided");
  EXPECT_EQ(v["method"], "conformal");
  EXPECT_EQ(v["quantile"], 0.9);
  EXPECT_NEAR(v["ood_total"].get<double>(), 100.0 / 3.0, 1e-9);
  EXPECT_EQ(v["fail_total"], 100.0);
  EXPECT_EQ(v["succ_total"], 100.0);
  EXPECT_NEAR(v["mean"].get<double>(), 700.0 / 9.0, 1e-9);
  EXPECT_EQ(v["undecided"], 2);
  EXPECT_EQ(v["videos"], 8);
  EXPECT_EQ(v["baseline"]["detector"], "frame_stats");
  EXPECT_EQ(v["baseline"]["ood_total"], 100.0);
  EXPECT_TRUE(v["ceiling"].is_null());
  // The baseline as the detector, no baseline beside it.
  EXPECT_EQ(v["band_reference"], "trajectory");
  v = wmfc::verdict_json(report, "frame_stats", "constant", wmfc::Ceiling{60, 90, 80}, 30, "last",
                         "pair");
  EXPECT_EQ(v["detector"], "frame_stats");
  EXPECT_EQ(v["band_window"], 30);
  EXPECT_EQ(v["band_statistic"], "last");
  EXPECT_EQ(v["band_reference"], "pair");
  EXPECT_EQ(v["ceiling"]["fail_total"], 90.0);
  EXPECT_NEAR(v["ceiling"]["mean"].get<double>(), 230.0 / 3.0, 1e-12);
  EXPECT_EQ(error_of([&] { wmfc::verdict_json(report, "mahalanobis", "constant", {}); }),
            "verdict: the detector's metric 'mahalanobis' was not evaluated; evaluate it "
            "(calibration.metrics) or set eval.detector");

  TempDir dir;
  const auto file = dir.path / "ceiling.json";
  wmfc::atomic_write_text(file, R"({"kind": "wmfc-ceiling", "ood_total": 61.5,
                                    "fail_total": 90, "succ_total": 88.25})");
  const wmfc::Ceiling c = wmfc::read_ceiling(file);
  EXPECT_EQ(c.ood_total, 61.5);
  EXPECT_EQ(c.succ_total, 88.25);
  wmfc::atomic_write_text(file, R"({"kind": "wmfc-ceiling", "ood_total": 61.5})");
  EXPECT_EQ(error_of([&] { wmfc::read_ceiling(file); }),
            file.string() + ": fail_total: missing or not a number");
  wmfc::atomic_write_text(file, R"({"kind": "wmfc-accuracy"})");
  EXPECT_EQ(error_of([&] { wmfc::read_ceiling(file); }),
            file.string() +
                ": not a ceiling result (kind is not 'wmfc-ceiling'; "
                "studies/ceiling.py writes one)");
}

namespace {

// A two-sided evaluation of three videos: bands of n = 9 with maxima step·(1..9) and minima
// step·(1..9)/10, q = 0.8 (each tail at 0.9: η = 9·step, η_lo = step/10, empirical rule).
std::vector<wmfc::PerVideoRow> two_sided_rows() {
  const auto band = [](double step) {
    std::vector<std::pair<std::string, double>> maxima, minima;
    for (int i = 1; i <= 9; ++i) {
      maxima.emplace_back("c" + std::to_string(i), step * i);
      minima.emplace_back("c" + std::to_string(i), step * i / 10.0);
    }
    return wmfc::make_two_sided_band("reconstruction_error", maxima, minima,
                                     wmfc::QuantileMethod::kEmpirical);
  };
  const wmfc::DecisionFunction f({band(1.0), band(10.0)}, 0.8);
  const wmfc::PairTiming timing{10.0, 1};
  struct Video {
    const char* id;
    wmfc::VideoClass c;
    std::vector<double> s, f;
  };
  const Video videos[] = {
      {"s1", wmfc::VideoClass::kSuccess, {0.5, 2.0}, {0.5, 0.2}},   // f: min 0.2 < 1 → success
      {"f1", wmfc::VideoClass::kFailure, {0.05, 2.0}, {5.0, 6.0}},  // s: min 0.05 < 0.1 → failure
      {"o1", wmfc::VideoClass::kOod, {0.02, 0.5}, {0.3, 0.4}},      // both below: OOD
  };
  std::vector<wmfc::PerVideoRow> rows;
  for (const Video& v : videos) {
    wmfc::ManifestEntry e;
    e.id = v.id;
    e.video_class = v.c;
    e.fps = 10.0;
    e.onset_s = 0.5;
    rows.push_back(wmfc::per_video_row(e, f.decide({v.s, v.f}, timing)));
  }
  return rows;
}

}  // namespace

TEST(Report, TwoSidedRowsTablesAndCaptions) {
  const auto rows = two_sided_rows();
  EXPECT_EQ(rows[0].test, wmfc::ScoreTest::kTwoSided);
  EXPECT_DOUBLE_EQ(rows[0].classes[kF].eta_low, 1.0);
  EXPECT_DOUBLE_EQ(rows[1].classes[kS].min, 0.05);
  EXPECT_TRUE(rows[1].fired(kS));   // on its minimum
  EXPECT_FALSE(rows[1].fired(kF));  // 5..6 inside [1, 90]
  // Conformal at tail level 0.9 with n = 9: k = 9 <= n, finite: [m_(1), s_(9)].
  EXPECT_DOUBLE_EQ(rows[0].classes[kS].eta_conformal_low, 0.1);
  EXPECT_EQ(rows[0].classes[kS].eta_conformal, 9.0);

  TempDir dir;
  const fs::path file = dir.path / "per_video.csv";
  wmfc::write_per_video_csv(file, rows);
  const auto back = wmfc::read_per_video_csv(file);
  ASSERT_EQ(back.size(), 3u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].test, rows[i].test);
    for (const auto c : wmfc::kModelClasses) {
      const auto &a = rows[i].classes[c], &b = back[i].classes[c];
      for (auto [x, y] : {std::pair{a.eta_low, b.eta_low},
                          {a.eta_conformal_low, b.eta_conformal_low},
                          {a.min, b.min}}) {
        EXPECT_TRUE(same(x, y)) << i << " " << wmfc::to_string(c) << ": " << x << " vs " << y;
      }
    }
  }

  const auto report =
      wmfc::build_report(back, wmfc::TableOptions{wmfc::ClassReadout::kAtEnd, {}, {}});
  EXPECT_EQ(report.test, wmfc::ScoreTest::kTwoSided);
  const auto& acc = report.accuracy[0].rows[0];
  EXPECT_EQ(acc.ood_total.hits, 1);
  EXPECT_EQ(acc.class_total[kF].hits, 1);
  EXPECT_EQ(acc.class_total[kS].hits, 1);
  // Coverage: s1's success-model band holds (0.5 .. 2.0 inside [0.1, 9]); f1's failure band holds.
  const auto& cov = report.coverage[0].rows[0];
  EXPECT_EQ(cov.classes[kS].covered, 1);
  EXPECT_EQ(cov.classes[kF].covered, 1);
  EXPECT_DOUBLE_EQ(cov.classes[kS].band_high, 1.0);  // min(1, 0.9 + 1/10)
  const std::string md = wmfc::render_table(report, ReportTable::kAccuracy, TableFormat::kMarkdown);
  EXPECT_NE(md.find("thresholds: two-sided: η is the ⌈n·q′⌉-th smallest of the n calibration "
                    "maxima and η_lo the ⌈n·q′⌉-th largest of their minima, q′ = (1+q)/2; a "
                    "detector fires when its running maximum exceeds η or its running minimum "
                    "falls below η_lo (empirical quantile per tail, the paper's rule)\n\n"),
            std::string::npos)
      << md;
  const json j =
      json::parse(wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kJson));
  EXPECT_EQ(j["test"], "two_sided");
  EXPECT_EQ(j["rule"], "conformal");
  EXPECT_NE(wmfc::render_table(report, ReportTable::kCoverage, TableFormat::kMarkdown)
                .find("inside its band (score <= η and minimum >= η_lo), against the CP band "
                      "[q, (1+q)/2 + 1/(n+1)]"),
            std::string::npos);
  const std::string all = wmfc::report_markdown(report);
  EXPECT_NE(all.find("| Reconstruct. error | failure | 9   | [1, 90]  |"), std::string::npos)
      << all;
  // A version-1 file is one-sided: rows of both tests do not make one report.
  auto mixed = wmfc::read_per_video_csv(kPerVideoSmallCsv);
  mixed.front().test = wmfc::ScoreTest::kTwoSided;
  EXPECT_EQ(error_of([&] { wmfc::build_report(mixed, wmfc::TableOptions{}); }),
            "per-video results: video 's2', metric 'latent_pred_error', q=0.9 uses a one_sided "
            "test, video 's1', metric 'latent_pred_error', q=0.9 a two_sided one; every table "
            "needs one test");
}

namespace {

const fs::path kFixtures = fs::path(WMFC_SOURCE_DIR) / "tests/eval/data";

// Every field of two rows equal (NaN equals NaN).
void expect_same_rows(const std::vector<wmfc::PerVideoRow>& a,
                      const std::vector<wmfc::PerVideoRow>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto &x = a[i], &y = b[i];
    EXPECT_EQ(x.id, y.id) << i;
    EXPECT_EQ(x.video_class, y.video_class) << i;
    EXPECT_EQ(x.scenario, y.scenario) << i;
    EXPECT_EQ(x.metric, y.metric) << i;
    EXPECT_EQ(x.method, y.method) << i;
    EXPECT_EQ(x.test, y.test) << i;
    EXPECT_EQ(x.pairs, y.pairs) << i;
    EXPECT_EQ(x.k_hat_frame, y.k_hat_frame) << i;
    EXPECT_EQ(x.decision_at_detection, y.decision_at_detection) << i;
    EXPECT_EQ(x.decision_at_end, y.decision_at_end) << i;
    EXPECT_EQ(x.undecided, y.undecided) << i;
    for (auto [u, v] : {std::pair{x.fps, y.fps},
                        {x.onset_s, y.onset_s},
                        {x.quantile, y.quantile},
                        {x.k_hat_s, y.k_hat_s}})
      EXPECT_TRUE(same(u, v)) << i << ": " << u << " vs " << v;
    for (const auto c : wmfc::kModelClasses) {
      const auto &xc = x.classes[c], &yc = y.classes[c];
      EXPECT_EQ(xc.n, yc.n) << i;
      for (auto [u, v] : {std::pair{xc.eta, yc.eta},
                          {xc.eta_low, yc.eta_low},
                          {xc.eta_conformal, yc.eta_conformal},
                          {xc.eta_conformal_low, yc.eta_conformal_low},
                          {xc.score, yc.score},
                          {xc.min, yc.min},
                          {xc.p, yc.p},
                          {xc.fired_s, yc.fired_s}})
        EXPECT_TRUE(same(u, v)) << i << " " << wmfc::to_string(c) << ": " << u << " vs " << v;
    }
  }
}

// The rows of tests/eval/data/per_video_two_sided_v2.csv, which the wmfc of per_video format
// version 2 (before per-class records) wrote from these videos: two-sided empirical bands of
// n = 9 with maxima step·(1..9) and minima step·(1..9)/10, q ∈ {0.5, 0.8, 0.9, 1}, 10 fps, skip 2.
std::vector<wmfc::PerVideoRow> two_sided_v2_rows() {
  const auto band = [](double step) {
    std::vector<std::pair<std::string, double>> maxima, minima;
    for (int i = 1; i <= 9; ++i) {
      maxima.emplace_back("c" + std::to_string(i), step * i);
      minima.emplace_back("c" + std::to_string(i), step * i / 10.0);
    }
    return wmfc::make_two_sided_band("reconstruction_error", maxima, minima,
                                     wmfc::QuantileMethod::kEmpirical);
  };
  struct Video {
    const char* id;
    wmfc::VideoClass c;
    std::vector<double> s, f;
  };
  const Video videos[] = {
      {"s1", kS, {0.5, 2.0, 3}, {0.5, 0.2, 30}},
      {"s2", kS, {5, 6, 7}, {50, 60, 70}},
      {"s3", kS, {1, 8.5, 9.5}, {10, 95, 1}},
      {"f1", kF, {0.05, 2.0, 20}, {5.0, 6.0, 7}},
      {"f2", kF, {4, 4, 4}, {45, 40, 85}},
      {"o1", wmfc::VideoClass::kOod, {0.02, 0.5, 100}, {0.3, 0.4, 200}},
      {"o2", wmfc::VideoClass::kOod, {10, 0.5, 1}, {100, 0.4, 1}},
      {"o3", wmfc::VideoClass::kOod, {3, 3, 3}, {30, 30, 30}},
  };
  std::vector<wmfc::PerVideoRow> rows;
  for (double q : {0.5, 0.8, 0.9, 1.0}) {
    const wmfc::DecisionFunction f({band(1.0), band(10.0)}, q);
    for (const Video& v : videos) {
      wmfc::ManifestEntry e;
      e.id = v.id;
      e.video_class = v.c;
      e.fps = 10.0;
      e.onset_s = 0.3;
      e.scenario = "x";
      rows.push_back(wmfc::per_video_row(e, f.decide({v.s, v.f}, wmfc::PairTiming{10.0, 2})));
    }
  }
  return rows;
}

// Every table in every format, as tests/eval/data/tables_*.golden holds them.
std::string all_tables(const wmfc::EvalReport& report) {
  std::string out;
  for (auto t : {ReportTable::kAccuracy, ReportTable::kDetectionTimes, ReportTable::kAuroc,
                 ReportTable::kCoverage}) {
    for (auto [f, ext] : {std::pair{TableFormat::kMarkdown, ".md"},
                          {TableFormat::kLatex, ".tex"},
                          {TableFormat::kCsv, ".csv"},
                          {TableFormat::kJson, ".json"}}) {
      out += std::string("==> ") + wmfc::table_stem(t) + ext + " <==\n" +
             wmfc::render_table(report, t, f);
    }
  }
  return out;
}

}  // namespace

// Version 3's columns follow the record: the shared fields, then each ClassRow field per class.
TEST(PerVideoCsv, Version3HeaderDerivesFromTheRecord) {
  TempDir dir;
  const fs::path file = dir.path / "per_video.csv";
  wmfc::write_per_video_csv(file, wmfc::read_per_video_csv(kPerVideoSmallCsv));
  const std::string text = wmfc::read_text(file);
  EXPECT_EQ(text.substr(0, text.find('\n', text.find('\n') + 1) + 1),
            "# wmfc per_video format_version 3\n"
            "id,class,scenario,fps,onset_s,metric,quantile,method,test,pairs,k_hat_s,k_hat_frame,"
            "decision_at_detection,decision_at_end,undecided,n_success,n_failure,eta_success,"
            "eta_failure,eta_low_success,eta_low_failure,eta_conformal_success,"
            "eta_conformal_failure,eta_conformal_low_success,eta_conformal_low_failure,"
            "score_success,score_failure,min_success,min_failure,p_success,p_failure,"
            "fired_s_success,fired_s_failure\n");
}

// A file of the previous version (its firing times in t_<class>_s) reads as the rows today's
// decision gives on the same videos, and rewrites as version 3 without a change.
TEST(PerVideoCsv, Version2FileReadsAsTodaysDecisions) {
  const fs::path v2 = kFixtures / "per_video_two_sided_v2.csv";
  EXPECT_EQ(wmfc::read_csv(v2, "per_video", wmfc::kPerVideoFormatVersion).format_version, 2);
  const auto rows = wmfc::read_per_video_csv(v2);
  ASSERT_EQ(rows.size(), 32u);
  const auto today = two_sided_v2_rows();
  expect_same_rows(rows, today);
  EXPECT_DOUBLE_EQ(rows[3].classes[kS].fired_s, 0.2);  // f1: min 0.05 < 0.1 on pair 0
  EXPECT_TRUE(std::isnan(rows[3].classes[kF].fired_s));
  TempDir dir;
  const fs::path v3 = dir.path / "per_video.csv";
  wmfc::write_per_video_csv(v3, rows);
  EXPECT_EQ(wmfc::read_csv(v3, "per_video", wmfc::kPerVideoFormatVersion).format_version, 3);
  expect_same_rows(wmfc::read_per_video_csv(v3), today);
}

// The tables of a version-1 and of a version-2 file, byte for byte as the wmfc of per_video
// format version 2 wrote them (tests/eval/data/tables_*.golden).
TEST(Report, TablesAreTheGoldenFiles) {
  EXPECT_EQ(all_tables(small_report()), wmfc::read_text(kFixtures / "tables_small.golden"));
  const auto two_sided =
      wmfc::tables_from_per_video_csv(kFixtures / "per_video_two_sided_v2.csv",
                                      wmfc::TableOptions{wmfc::ClassReadout::kAtEnd, {}, {}});
  EXPECT_EQ(all_tables(two_sided), wmfc::read_text(kFixtures / "tables_two_sided_v2.golden"));
  EXPECT_EQ(all_tables(wmfc::build_report(two_sided_v2_rows(),
                                          wmfc::TableOptions{wmfc::ClassReadout::kAtEnd, {}, {}})),
            wmfc::read_text(kFixtures / "tables_two_sided_v2.golden"));
}

// report.html as written (no browser: tests/eval/report_browser_test.cpp opens it in Chromium):
// self-contained, its accuracy cells equal accuracy.json, its data block holds every
// per_video.csv row and every video's traces.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>

#include "core/artifacts.h"
#include "tests/core/test_util.h"
#include "tests/eval/report_html_fixture.h"

using nlohmann::json;
using wmfc::test::TempDir;

namespace {

TEST(ReportHtml, IsSelfContainedAndItsTablesEqualAccuracyJson) {
  TempDir dir;
  const wmfc::testing::SmallReport small(dir.path);
  const std::string html = wmfc::read_text(dir.path / "report.html");
  // Nothing is fetched: no external script, style sheet, image or font; the only URL is the
  // SVG namespace the script creates elements in.
  for (const char* fetch : {"src=", "<link", "href=", "@import", "url("})
    EXPECT_EQ(html.find(fetch), std::string::npos) << fetch;
  std::size_t urls = 0;
  for (std::size_t at = html.find("http"); at != std::string::npos; at = html.find("http", at + 1)) {
    EXPECT_EQ(html.compare(at, 26, "http://www.w3.org/2000/svg"), 0) << html.substr(at, 60);
    ++urls;
  }
  EXPECT_EQ(urls, 1u);

  const auto cells = wmfc::testing::accuracy_cells(html);
  const auto expected = wmfc::testing::accuracy_json_cells(
      json::parse(wmfc::read_text(dir.path / "accuracy.json")));
  ASSERT_EQ(expected.size(), 2u * 2u * 6u);  // 2 quantiles × 2 metrics × 6 columns
  EXPECT_EQ(cells, expected);
  EXPECT_NE(html.find("<section id=\"verdict\">\n<p>At q = 0.90"), std::string::npos);
  EXPECT_NE(html.find("is <strong>Mahalanobis</strong>"), std::string::npos);
  for (const char* table : {"accuracy", "detection_times", "auroc", "coverage"})
    EXPECT_NE(html.find(std::string("<section class=\"table\" id=\"") + table), std::string::npos);
}

TEST(ReportHtml, DataBlockHoldsEveryRowAndTrace) {
  TempDir dir;
  const wmfc::testing::SmallReport small(dir.path);
  const std::string html = wmfc::read_text(dir.path / "report.html");
  const std::string open = "<script type=\"application/json\" id=\"wmfc-data\">";
  const auto begin = html.find(open) + open.size();
  const json data = json::parse(html.substr(begin, html.find("</script>", begin) - begin));
  ASSERT_EQ(data.at("rows").size(), small.rows.size());
  std::set<std::string> ids;
  for (const auto& r : small.rows)
    ids.insert(r.id);
  EXPECT_EQ(data.at("videos").size(), ids.size());
  EXPECT_EQ(data.at("metric"), "mahalanobis");  // the verdict's best
  EXPECT_DOUBLE_EQ(data.at("quantile").get<double>(), 0.95);  // the detection-time level
  // Row 0 of the CSV, and the first video's traces: as many points as pairs, per model, with the
  // CSV's first score (six significant digits) and time.
  const json& row = data.at("rows")[0];
  EXPECT_EQ(row.at("id"), small.rows[0].id);
  EXPECT_DOUBLE_EQ(row.at("eta").at("success").get<double>(), small.rows[0].classes[wmfc::VideoClass::kSuccess].eta);
  const json& trace = data.at("traces").at("latent_pred_error").at("s1");
  std::size_t pairs = 0;
  for (const auto& f : small.frames)
    pairs += f.id == "s1" && f.metric == "latent_pred_error" && f.model == wmfc::VideoClass::kSuccess;
  EXPECT_EQ(trace.at("t").size(), pairs);
  EXPECT_EQ(trace.at("failure").size(), pairs);
  EXPECT_NEAR(trace.at("success")[0].get<double>(), 0.3069424635108937, 1e-6);
  EXPECT_DOUBLE_EQ(trace.at("t")[0].get<double>(), 0.1);
}

// frame_scores.csv round trip, and the reader's error naming file, line and column.
TEST(ReportHtml, FrameScoresCsvRoundTrip) {
  TempDir dir;
  const auto frames = wmfc::read_frame_scores_csv(wmfc::testing::kFrameScoresSmallCsv);
  ASSERT_EQ(frames.size(), 1920u);
  wmfc::write_frame_scores_csv(dir.path / "f.csv", frames);
  const auto again = wmfc::read_frame_scores_csv(dir.path / "f.csv");
  ASSERT_EQ(again.size(), frames.size());
  EXPECT_EQ(again[7].id, frames[7].id);
  EXPECT_EQ(again[7].model, frames[7].model);
  EXPECT_EQ(again[7].score, frames[7].score);
  const auto bad = dir.write("bad.csv",
                             "# wmfc frame_scores format_version 1\n"
                             "id,class,metric,model,pair,frame,time_s,score\n"
                             "a,sucess,m,success,0,1,0.1,2\n");
  EXPECT_EQ(wmfc::test::error_of([&] { wmfc::read_frame_scores_csv(bad); }),
            bad.string() + ":3: column 'class': expected success|failure|ood, got 'sucess'");
}

}  // namespace

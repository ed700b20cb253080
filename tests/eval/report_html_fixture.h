// What the report.html tests share: the hand-made per_video.csv and frame_scores.csv of the
// table tests, the report files written from them, and the accuracy cells of a page (raw or as
// Chromium's DOM) beside the numbers of accuracy.json.
#pragma once

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <tuple>

#include "core/artifacts.h"
#include "eval/report.h"
#include "eval/report_html.h"
#include "tests/eval/per_video_small.h"

namespace wmfc::testing {

inline const std::filesystem::path kFrameScoresSmallCsv =
    std::filesystem::path(WMFC_SOURCE_DIR) / "tests/eval/data/frame_scores_small.csv";

// (quantile text as in data-quantile, metric, column key) → the cell's text.
using CellMap = std::map<std::tuple<std::string, std::string, std::string>, std::string>;

// The cells of every <table class="wmfc-table" data-table="accuracy"> of `html`.
inline CellMap accuracy_cells(const std::string& html) {
  CellMap cells;
  const std::regex table(
      "<table class=\"wmfc-table\" data-table=\"accuracy\" data-quantile=\"([0-9.]+)\">"
      "([\\s\\S]*?)</table>");
  const std::regex row("<tr data-metric=\"([a-z_0-9]+)\">([\\s\\S]*?)</tr>");
  const std::regex cell("<td data-key=\"([a-z_]+)\"[^>]*>(?:<strong>)?([^<]*)");
  for (std::sregex_iterator t(html.begin(), html.end(), table), end; t != end; ++t) {
    const std::string q = (*t)[1], body = (*t)[2];
    for (std::sregex_iterator r(body.begin(), body.end(), row); r != end; ++r) {
      const std::string metric = (*r)[1], cells_text = (*r)[2];
      for (std::sregex_iterator c(cells_text.begin(), cells_text.end(), cell); c != end; ++c)
        cells[{q, metric, (*c)[1]}] = (*c)[2];
    }
  }
  return cells;
}

// The same cells from accuracy.json: each rate as 100·hits/total with two decimals (a dash for
// no videos), the (0,0) count as an integer.
inline CellMap accuracy_json_cells(const nlohmann::json& doc) {
  CellMap cells;
  for (const auto& table : doc.at("tables")) {
    char q[32];
    std::snprintf(q, sizeof q, "%.15g", table.at("quantile").get<double>());
    for (const auto& row : table.at("rows")) {
      const std::string metric = row.at("metric");
      for (const char* key : {"ood_succ", "ood_fail", "ood_total", "fail_total", "succ_total"}) {
        const auto& rate = row.at(key);
        const double hits = rate.at("hits"), total = rate.at("total");
        char text[32];
        std::snprintf(text, sizeof text, "%.2f", 100.0 * hits / total);
        cells[{q, metric, key}] = total == 0 ? "\xE2\x80\x93" : text;
      }
      cells[{q, metric, "undecided"}] = std::to_string(row.at("undecided").get<long>());
    }
  }
  return cells;
}

// The report files of the small per_video.csv and frame_scores.csv, report.html included, in
// `folder`; the rows.
struct SmallReport {
  std::vector<PerVideoRow> rows;
  std::vector<FrameScoreRow> frames;
  EvalReport report;
  explicit SmallReport(const std::filesystem::path& folder)
      : rows(read_per_video_csv(kPerVideoSmallCsv)),
        frames(read_frame_scores_csv(kFrameScoresSmallCsv)),
        report(build_report(rows, TableOptions{})) {
    write_report(report, folder);
    write_report_html(report, rows, frames, folder);
  }
};

}  // namespace wmfc::testing

// Result files of `wmfc eval` (formats in docs/calibration.md), every one written atomically:
//   per_video.csv     one row per test video × metric × quantile: the whole evaluation; every
//                     table below is a function of it (tables_from_per_video_csv)
//   frame_scores.csv  every per-pair score, for the detection-band figures
//   accuracy.*, detection_times.*, auroc.*, coverage.*   in md, tex (booktabs), csv and json,
//                     each table described once and written by eval/table_model.h's writers
//   report.md         all tables and the thresholds, as printed to stdout, and the verdict
//                     (eval/summary.h)
//   verdict.json      eval.detector's decision beside the baseline and the ceiling
//                     (eval/summary.h verdict_json; written by stage::eval)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/manifest.h"
#include "eval/decision.h"
#include "eval/tables.h"
#include "eval/text_table.h"

namespace wmfc {

// 2: the conformal thresholds beside the decision's; 3: the columns follow PerVideoRow, the shared
// ones first, then "<field>_<class>" per ClassRow field (t_<class>_s became fired_s_<class>).
constexpr int kPerVideoFormatVersion = 3;
constexpr int kFrameScoresFormatVersion = 1;
constexpr int kTablesFormatVersion = 2;  // 2: a `rule` column / field naming the threshold rule

void write_per_video_csv(const std::filesystem::path& file, const std::vector<PerVideoRow>& rows);
// DataError naming file, line and column for anything that does not parse.
std::vector<PerVideoRow> read_per_video_csv(const std::filesystem::path& file);
// The tables from per_video.csv alone.
EvalReport tables_from_per_video_csv(const std::filesystem::path& file,
                                     const TableOptions& options);

// One per-pair score of one model.
struct FrameScoreRow {
  std::string id;
  VideoClass video_class = VideoClass::kSuccess;
  std::string metric;
  VideoClass model = VideoClass::kSuccess;  // which world model scored it (success | failure)
  std::int64_t pair = 0;
  std::int64_t frame = 0;  // PairTiming::frame_of_pair
  double seconds = 0.0;    // PairTiming::seconds_of_pair
  double score = 0.0;
};

// Appends one row per pair of `pair_scores`.
void append_frame_scores(std::vector<FrameScoreRow>& rows, const ManifestEntry& video,
                         const std::string& metric, VideoClass model,
                         const std::vector<double>& pair_scores, const PairTiming& timing);
void write_frame_scores_csv(const std::filesystem::path& file,
                            const std::vector<FrameScoreRow>& rows);
// DataError naming file, line and column for anything that does not parse.
std::vector<FrameScoreRow> read_frame_scores_csv(const std::filesystem::path& file);

enum class ReportTable { kAccuracy, kDetectionTimes, kAuroc, kCoverage };

// File stem of a table: "accuracy", "detection_times", "auroc", "coverage".
const char* table_stem(ReportTable table);
std::string render_table(const EvalReport& report, ReportTable table, TableFormat format);

// The four tables as HTML sections (<section id="accuracy">…), for report.html.
std::string report_tables_html(const EvalReport& report);

// Every table in Markdown, with a header line naming the test set and the class readout.
std::string report_markdown(const EvalReport& report);

// Writes the four tables in four formats and report.md (report_markdown and the verdict) into
// `folder`; returns the files.
std::vector<std::filesystem::path> write_report(const EvalReport& report,
                                                const std::filesystem::path& folder);

}  // namespace wmfc

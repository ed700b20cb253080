// The parts of report.md beyond the four tables: the thresholds every table was computed with,
// and a short verdict a newcomer can read.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "eval/tables.h"

namespace wmfc {

// Markdown: per metric and model the calibration size n and, per quantile, η under the decision
// rule and (when that rule is not the conformal one) the conformal η the coverage table uses.
std::string thresholds_markdown(const EvalReport& report);

// Mean of OOD (Total), Fail (Total) and Succ (Total) in %, over the classes with test videos;
// NaN when there are none.
double mean_class_accuracy(const AccuracyRow& row);

// The best metric at the lowest evaluated level, by mean_class_accuracy (ties: fewer (0,0)
// decisions, then table order), among the world-model metrics (every metric but frame_stats;
// frame_stats itself when it is the only one), and the frame-statistics baseline beside it.
struct Verdict {
  double quantile = 0.0;
  AccuracyRow best;
  std::optional<AccuracyRow> baseline;  // frame_stats, when evaluated and not `best`
};
Verdict verdict_of(const EvalReport& report);

// Per-class accuracies (%) of the separability ceiling: a supervised three-class classifier given
// OOD training videos (studies/ceiling.py), a measuring stick for the detector, never one.
struct Ceiling {
  double ood_total = 0;
  double fail_total = 0;
  double succ_total = 0;
};
// Reads a studies/ceiling.py result (kind wmfc-ceiling). DataError naming the file otherwise.
Ceiling read_ceiling(const std::filesystem::path& file);

// verdict.json: the decision of one detector, `detector` (a metric key the report holds), at the
// lowest evaluated level, beside the frame-statistics baseline decided the same way and the
// ceiling, when measured (null otherwise):
//   {"kind": "wmfc-verdict", "format_version": 1, "detector", "band", "band_window",
//    "band_statistic", "band_reference", "test",
//    "method", "quantile", "ood_total", "fail_total", "succ_total", "mean", "undecided", "videos",
//    "baseline": {"detector": "frame_stats", …the same fields} | null,
//    "ceiling": {"ood_total", "fail_total", "succ_total", "mean"} | null}
// Accuracies in %, undecided a count of videos; `band`, `band_window`, `band_statistic` and
// `band_reference` describe the detector's bands (calibration/bands.h). DataError when the report lacks
// `detector`.
nlohmann::ordered_json verdict_json(const EvalReport& report, const std::string& detector,
                                    const std::string& band, const std::optional<Ceiling>& ceiling,
                                    std::int64_t band_window = 1,
                                    const std::string& band_statistic = "extremes",
                                    const std::string& band_reference = "trajectory");

// Markdown "## Verdict": the verdict in words, and where the tables (in `folder`) and the figures
// are. Ends report.md and the output of `wmfc eval`.
std::string verdict_markdown(const EvalReport& report, const std::filesystem::path& folder);

}  // namespace wmfc

// The parts of report.md beyond the four tables: the thresholds every table was computed with,
// and a short verdict a newcomer can read.
#pragma once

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

// Markdown "## Verdict": the verdict in words, and where the tables (in `folder`) and the figures
// are. Ends report.md and the output of `wmfc eval`.
std::string verdict_markdown(const EvalReport& report, const std::filesystem::path& folder);

}  // namespace wmfc

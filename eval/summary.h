// The parts of report.md beyond the four tables: the thresholds every table was computed with.
#pragma once

#include <string>

#include "eval/tables.h"

namespace wmfc {

// Markdown: per metric and model the calibration size n and, per quantile, η under the decision
// rule and (when that rule is not the conformal one) the conformal η the coverage table uses.
std::string thresholds_markdown(const EvalReport& report);

}  // namespace wmfc

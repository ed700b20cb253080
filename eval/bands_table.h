// The thresholds of a bands file as a Markdown table (`wmfc calibrate` prints it; report.md has
// them per quantile too).
#pragma once

#include <string>

#include "calibration/bands.h"

namespace wmfc {

// Per metric and model: n and, per quantile, η under `method` (the detectors' rule) and, when
// that is not the conformal rule, the conformal η (the coverage table's) beside it; [η_lo, η_hi]
// for a two-sided test. Metrics in the tables' order, then a line naming the rules.
std::string bands_thresholds_markdown(const Bands& bands, QuantileMethod method);

}  // namespace wmfc

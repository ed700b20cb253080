#include "eval/summary.h"

#include <cmath>

#include "calibration/scores.h"
#include "eval/text_table.h"

namespace wmfc {

namespace {

std::string eta_text(double eta) {
  if (std::isnan(eta)) return text::dash(TableFormat::kMarkdown);
  if (std::isinf(eta)) return eta > 0 ? "+∞" : "−∞";
  return text::format("%.4g", eta);
}

}  // namespace

std::string thresholds_markdown(const EvalReport& report) {
  const bool both = report.method != QuantileMethod::kConformal;
  text::TextTable t;
  t.header = {"Metric", "Model", "n"};
  for (double q : report.quantiles) {
    t.header.push_back("η q=" + text::quantile_text(q));
    if (both) t.header.push_back("CP η q=" + text::quantile_text(q));
  }
  for (const ThresholdRow& row : report.thresholds) {
    for (const bool success : {true, false}) {
      std::vector<std::string> cells = {metric_label(row.metric), success ? "success" : "failure",
                                        std::to_string(success ? row.n_success : row.n_failure)};
      for (const ThresholdCell& c : row.cells) {
        cells.push_back(eta_text(success ? c.eta_success : c.eta_failure));
        if (both) cells.push_back(eta_text(success ? c.conformal_success : c.conformal_failure));
      }
      t.rows.push_back(cells);
    }
  }
  std::string out = "### Thresholds η\n\n";
  out += both ? "η: the detectors' thresholds (accuracy and detection-time tables), the ⌈n·q⌉-th "
                "smallest of the n calibration scores (empirical quantile, the paper's rule); "
                "CP η: the finite-sample conformal threshold, the ⌈(n+1)·q⌉-th (+∞ when that "
                "rank exceeds n), which the coverage table uses\n\n"
              : "η: the finite-sample conformal threshold, the ⌈(n+1)·q⌉-th smallest of the n "
                "calibration scores (+∞ when that rank exceeds n), for every table\n\n";
  return out + text::markdown(t) + "\n";
}

}  // namespace wmfc

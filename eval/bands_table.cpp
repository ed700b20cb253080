#include "eval/bands_table.h"

#include <fmt/format.h>

#include <algorithm>
#include <vector>

#include "calibration/scores.h"

namespace wmfc {

std::string bands_thresholds_markdown(const Bands& bands, QuantileMethod method) {
  const bool both = method != QuantileMethod::kConformal;
  std::string out = "| Metric | Model | n |";
  std::string rule = "|---|---|---:|";
  for (double q : bands.quantiles) {
    out += fmt::format(" η@{:.2f} |", q) + (both ? fmt::format(" CP η@{:.2f} |", q) : "");
    rule += both ? "---:|---:|" : "---:|";
  }
  out += "\n" + rule + "\n";
  std::vector<std::string> metrics;
  for (const auto& entry : bands.success.metrics)
    metrics.push_back(entry.first);
  std::sort(metrics.begin(), metrics.end(),
            [](const auto& a, const auto& b) { return metric_order(a) < metric_order(b); });
  for (const auto& metric : metrics) {
    for (VideoClass c : {VideoClass::kSuccess, VideoClass::kFailure}) {
      const MetricBand& band = bands.band(c, metric);
      out += fmt::format("| {} | {} | {} |", metric_label(metric), to_string(c), band.n());
      // One-sided: η; two-sided: [η_lo, η_hi].
      const auto cell = [&](double q, QuantileMethod rule) {
        const double upper = band.threshold(q, rule).eta;
        if (band.test == ScoreTest::kOneSided) return fmt::format(" {:.6g} |", upper);
        return fmt::format(" [{:.6g}, {:.6g}] |", band.lower_threshold(q, rule).eta, upper);
      };
      for (double q : bands.quantiles) {
        out += cell(q, method);
        if (both) out += cell(q, QuantileMethod::kConformal);
      }
      out += "\n";
    }
  }
  return out + fmt::format("η: {} rule (the detectors'){}\n", to_string(method),
                           both ? "; CP η: the finite-sample conformal rule (coverage table)" : "");
}

}  // namespace wmfc

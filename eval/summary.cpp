#include "eval/summary.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "calibration/scores.h"
#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/text_table.h"

namespace wmfc {

namespace {

std::string eta_text(double eta) {
  if (std::isnan(eta)) return text::dash(TableFormat::kMarkdown);
  if (std::isinf(eta)) return eta > 0 ? "+∞" : "−∞";
  return text::format("%.4g", eta);
}

constexpr const char* kBaseline = "frame_stats";

std::string percent_text(double p) {
  return std::isnan(p) ? std::string("–") : text::format("%.2f %%", p);
}

// "OOD 9.43 %, Fail 32.43 %, Succ 40.00 % (mean 27.29 %)"
std::string accuracies_text(const AccuracyRow& row) {
  return "OOD " + percent_text(row.ood_total.percent()) + ", Fail " +
         percent_text(row.class_total[VideoClass::kFailure].percent()) + ", Succ " +
         percent_text(row.class_total[VideoClass::kSuccess].percent()) + " (mean " +
         percent_text(mean_class_accuracy(row)) + ")";
}

// Whether a ranks above b: higher mean (NaN last), then fewer (0,0) decisions; equal: neither.
bool ranks_above(const AccuracyRow& a, const AccuracyRow& b) {
  const double ma = mean_class_accuracy(a), mb = mean_class_accuracy(b);
  if (std::isnan(mb) && !std::isnan(ma)) return true;
  if (std::isnan(ma) || std::isnan(mb)) return false;
  if (ma != mb) return ma > mb;
  return a.undecided < b.undecided;
}

}  // namespace

double mean_class_accuracy(const AccuracyRow& row) {
  double sum = 0.0;
  int classes = 0;
  // The paper's order of the columns, which is the order of the sum.
  for (const Rate* r : {&row.ood_total, &row.class_total[VideoClass::kFailure],
                        &row.class_total[VideoClass::kSuccess]}) {
    if (r->total == 0) continue;
    sum += r->percent();
    ++classes;
  }
  return classes == 0 ? std::numeric_limits<double>::quiet_NaN() : sum / classes;
}

Verdict verdict_of(const EvalReport& report) {
  Verdict v;
  const AccuracyTable& table = report.accuracy.front();  // the lowest level
  v.quantile = table.quantile;
  const AccuracyRow* best = nullptr;
  const AccuracyRow* baseline = nullptr;
  for (const AccuracyRow& row : table.rows) {  // table order: the first of equals wins
    if (row.metric == kBaseline) {
      baseline = &row;
    } else if (!best || ranks_above(row, *best)) {
      best = &row;
    }
  }
  if (!best) {  // the baseline is the only metric
    v.best = *baseline;
    return v;
  }
  v.best = *best;
  if (baseline) v.baseline = *baseline;
  return v;
}

Ceiling read_ceiling(const std::filesystem::path& file) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(read_text(file));
  } catch (const nlohmann::json::exception& e) {
    throw DataError(file.string() + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object() || doc.value("kind", std::string()) != "wmfc-ceiling") {
    throw DataError(file.string() + ": not a ceiling result (kind is not 'wmfc-ceiling'; " +
                    "studies/ceiling.py writes one)");
  }
  Ceiling c;
  for (auto [key, value] :
       {std::pair{"ood_total", &c.ood_total}, std::pair{"fail_total", &c.fail_total},
        std::pair{"succ_total", &c.succ_total}}) {
    if (!doc.contains(key) || !doc[key].is_number())
      throw DataError(file.string() + ": " + key + ": missing or not a number");
    *value = doc[key].get<double>();
  }
  return c;
}

nlohmann::ordered_json verdict_json(const EvalReport& report, const std::string& detector,
                                    const std::string& band, const std::optional<Ceiling>& ceiling,
                                    std::int64_t band_window, const std::string& band_statistic,
                                    const std::string& band_reference) {
  const AccuracyTable& table = report.accuracy.front();  // the lowest level
  const auto row_of = [&](const std::string& metric) -> const AccuracyRow* {
    for (const AccuracyRow& row : table.rows) {
      if (row.metric == metric) return &row;
    }
    return nullptr;
  };
  const auto number = [](double v) {
    return std::isnan(v) ? nlohmann::ordered_json() : nlohmann::ordered_json(v);
  };
  const auto fields = [&](const AccuracyRow& row) {
    return nlohmann::ordered_json{
        {"detector", row.metric},
        {"ood_total", number(row.ood_total.percent())},
        {"fail_total", number(row.class_total[VideoClass::kFailure].percent())},
        {"succ_total", number(row.class_total[VideoClass::kSuccess].percent())},
        {"mean", number(mean_class_accuracy(row))},
        {"undecided", row.undecided},
        {"videos", row.videos}};
  };
  const AccuracyRow* chosen = row_of(detector);
  if (!chosen) {
    throw DataError("verdict: the detector's metric '" + detector +
                    "' was not evaluated; evaluate it (calibration.metrics) or set eval.detector");
  }
  nlohmann::ordered_json out = {{"kind", "wmfc-verdict"}, {"format_version", 1}};
  const nlohmann::ordered_json decided = fields(*chosen);
  for (const auto& [key, value] : decided.items())
    out[key] = value;
  out["band"] = band;
  out["band_window"] = band_window;
  out["band_statistic"] = band_statistic;
  out["band_reference"] = band_reference;
  out["test"] = to_string(report.test);
  out["method"] = to_string(report.method);
  out["quantile"] = table.quantile;
  const AccuracyRow* baseline = row_of(kBaseline);
  out["baseline"] = baseline ? fields(*baseline) : nlohmann::ordered_json();
  out["ceiling"] = nlohmann::ordered_json();
  if (ceiling) {
    out["ceiling"] = {
        {"ood_total", ceiling->ood_total},
        {"fail_total", ceiling->fail_total},
        {"succ_total", ceiling->succ_total},
        {"mean", (ceiling->ood_total + ceiling->fail_total + ceiling->succ_total) / 3}};
  }
  return out;
}

std::string verdict_markdown(const EvalReport& report, const std::filesystem::path& folder) {
  const Verdict v = verdict_of(report);
  const std::int64_t videos = v.best.videos;
  std::string out = "## Verdict\n\n";
  out += fmt::format(
      "At q = {} (the lowest level evaluated; thresholds by the {}{}) the best metric by the "
      "mean of OOD (Total), Fail (Total) and Succ (Total) is **{}**: {}. Inside both of its bands "
      "((0,0), {}): {} of {} test videos.\n",
      text::quantile_text(v.quantile),
      report.method == QuantileMethod::kEmpirical ? "empirical quantile, the paper's rule"
                                                  : "finite-sample conformal rule",
      report.test == ScoreTest::kTwoSided ? ", two-sided test" : "", metric_label(v.best.metric),
      accuracies_text(v.best), undecided_wording(report.undecided_as), v.best.undecided, videos);
  if (v.baseline) {
    const double gap = mean_class_accuracy(v.best) - mean_class_accuracy(*v.baseline);
    out += "\nThe frame-statistics baseline (no world model) reaches " +
           accuracies_text(*v.baseline) + ": " +
           (std::isnan(gap) ? std::string("no comparison")
            : gap > 0       ? fmt::format("the best metric is {:.2f} points above it", gap)
                            : std::string("no other metric beats it")) +
           ".\n";
  }
  out += "\nTables: " + (folder / "report.md").string() + " (all of them), " +
         (folder / "report.html").string() +
         " (the same in a browser, with the score distributions and every test video's traces), "
         "and accuracy, detection_times, auroc and coverage as .md, .tex, .csv "
         "and .json in " +
         folder.string() +
         "; per-video results in per_video.csv, per-pair scores in frame_scores.csv. Figures: "
         "scripts/plot_distributions.py and scripts/plot_detection_bands.py draw them from those "
         "files (./scripts/reproduce.sh does, into the same folder).\n";
  return out;
}

std::string thresholds_markdown(const EvalReport& report) {
  const bool both = report.method != QuantileMethod::kConformal;
  const bool two_sided = report.test == ScoreTest::kTwoSided;
  // η, or [η_lo, η] for a two-sided test.
  const auto cell = [&](double lower, double upper) {
    return two_sided ? "[" + eta_text(lower) + ", " + eta_text(upper) + "]" : eta_text(upper);
  };
  text::TextTable t;
  t.header = {"Metric", "Model", "n"};
  for (double q : report.quantiles) {
    t.header.push_back("η q=" + text::quantile_text(q));
    if (both) t.header.push_back("CP η q=" + text::quantile_text(q));
  }
  for (const ThresholdRow& row : report.thresholds) {
    for (VideoClass c : kModelClasses) {
      std::vector<std::string> cells = {metric_label(row.metric), to_string(c),
                                        std::to_string(row.n[c])};
      for (const ThresholdCell& at : row.cells) {
        const ThresholdCell::Class& t_c = at.classes[c];
        cells.push_back(cell(t_c.eta_low, t_c.eta));
        if (both) cells.push_back(cell(t_c.eta_conformal_low, t_c.eta_conformal));
      }
      t.rows.push_back(cells);
    }
  }
  std::string out = "### Thresholds η\n\n";
  out += both ? "η: the detectors' thresholds (accuracy and detection-time tables), the ⌈n·q⌉-th "
                "smallest of the n calibration scores (empirical quantile, the paper's rule); "
                "CP η: the finite-sample conformal threshold, the ⌈(n+1)·q⌉-th (+∞ when that "
                "rank exceeds n), which the coverage table uses"
              : "η: the finite-sample conformal threshold, the ⌈(n+1)·q⌉-th smallest of the n "
                "calibration scores (+∞ when that rank exceeds n), for every table";
  if (two_sided) {
    out +=
        "; two-sided: [η_lo, η], η from the calibration maxima and η_lo from their minima, "
        "each tail at level q′ = (1+q)/2 in place of q";
  }
  return out + "\n\n" + text::markdown(t) + "\n";
}

}  // namespace wmfc

// The four tables of the report, each described once as a TableModel (eval/table_model.h,
// whose writers give every format), and the report files.
#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibration/scores.h"
#include "core/artifacts.h"
#include "core/classes.h"
#include "eval/summary.h"
#include "eval/table_model.h"

namespace wmfc {
namespace fs = std::filesystem;
using text::latex_escape;
using text::percent_label;
using text::quantile_text;

namespace {

std::string readout_text(ClassReadout r) {
  return r == ClassReadout::kAtDetection ? "class read at the detection time k̂"
                                         : "class read on the whole trajectory";
}

// "3 success, 2 failure, 3 OOD test videos"
std::string videos_text(const EvalReport& r) {
  std::string out;
  for (VideoClass c : kVideoClasses) {
    out += (out.empty() ? "" : ", ") + std::to_string(r.videos.at(c)) + " " +
           (c == VideoClass::kOod ? "OOD" : to_string(c));
  }
  return out + " test videos";
}

// A model class as the paper's column headers abbreviate it: "Succ", "Fail".
const char* abbreviation(VideoClass c) {
  return c == VideoClass::kSuccess ? "Succ" : "Fail";
}

// A row without cells: the metric's key and its label as in the paper's tables.
TableRow row_of(const std::string& metric) {
  return {metric, metric_label(metric), {}};
}

// ---- accuracy ------------------------------------------------------------------------------

// The rates in the paper's column order: OOD (Succ), OOD (Fail), OOD (Total), Fail (Total),
// Succ (Total).
std::vector<const Rate*> accuracy_rates(const AccuracyRow& r) {
  using C = VideoClass;
  return {&r.ood_by[C::kSuccess], &r.ood_by[C::kFailure], &r.ood_total, &r.class_total[C::kFailure],
          &r.class_total[C::kSuccess]};
}

// Per column of rates, the best percentage of `table`, as the paper marks its best metric; NaN
// in a column where no metric is better than another (all equal, e.g. all 0).
std::vector<double> best_percents(const AccuracyTable& table) {
  std::vector<double> best(5, -1.0), worst(5, std::numeric_limits<double>::infinity());
  for (const auto& row : table.rows) {
    const auto rates = accuracy_rates(row);
    for (std::size_t c = 0; c < rates.size(); ++c) {
      const double p = rates[c]->percent();
      if (std::isnan(p)) continue;
      best[c] = std::max(best[c], p);
      worst[c] = std::min(worst[c], p);
    }
  }
  for (std::size_t c = 0; c < best.size(); ++c) {
    if (!(best[c] > worst[c])) best[c] = std::numeric_limits<double>::quiet_NaN();
  }
  return best;
}

TableModel accuracy_model(const EvalReport& report) {
  TableModel t;
  t.kind = "accuracy";
  t.json_kind = "wmfc-accuracy";
  t.quantiles = TableModel::Quantiles::kPerQuantile;
  t.rule = ThresholdRule{report.method, report.test};
  nlohmann::ordered_json videos = nlohmann::ordered_json::object();
  for (VideoClass c : kVideoClasses)
    videos[to_string(c)] = report.videos.at(c);
  t.json_fields = {{"readout", to_string(report.readout)}, {"videos", videos}};
  t.latex_comment = "accuracy table (booktabs, subcaption)";
  t.latex_subtables = true;
  t.latex_caption =
      "Detection accuracy (\\%) of all three classes: success, known failure, and OOD, for each "
      "quantile (" +
      latex_escape(videos_text(report)) + "; " +
      (report.readout == ClassReadout::kAtDetection ? "class read at the detection time"
                                                    : "class read on the whole trajectory") +
      ").";
  t.latex_label = "tab:accuracy";
  t.columns = {{"OOD (Succ)", "ood_succ", CellKind::kRate},
               {"OOD (Fail)", "ood_fail", CellKind::kRate},
               {"OOD (Total)", "ood_total", CellKind::kRate},
               {"Fail (Total)", "fail_total", CellKind::kRate},
               {"Succ (Total)", "succ_total", CellKind::kRate},
               {"(0,0)", "undecided", CellKind::kCount, false},
               {"", "videos", CellKind::kCount}};
  for (const auto& table : report.accuracy) {
    TableSection s;
    s.quantile = table.quantile;
    s.title = "Accuracy (%) at q = " + quantile_text(table.quantile);
    s.latex_caption = percent_label(table.quantile) + "\\% threshold";
    const std::vector<double> best = best_percents(table);
    for (const auto& row : table.rows) {
      TableRow r = row_of(row.metric);
      const auto rates = accuracy_rates(row);
      for (std::size_t c = 0; c < rates.size(); ++c)
        r.cells.push_back({*rates[c], rates[c]->percent() == best[c]});  // false for NaN
      r.cells.push_back({row.undecided});
      r.cells.push_back({row.videos});
      s.rows.push_back(r);
    }
    t.sections.push_back(s);
  }
  return t;
}

// ---- detection times -----------------------------------------------------------------------

TableModel detection_model(const EvalReport& report) {
  const DetectionTable& table = report.detection;
  TableModel t;
  t.kind = "detection_times";
  t.json_kind = "wmfc-detection-times";
  t.quantiles = TableModel::Quantiles::kOne;
  t.rule = ThresholdRule{report.method, report.test};
  t.json_fields = {{"quantile", table.quantile}, {"unit", "seconds"}};
  t.latex_comment = "detection-time table (booktabs, graphicx)";
  t.columns = {{"OOD (Succ)", "ood_succ", CellKind::kMeanSe},
               {"OOD (Fail)", "ood_fail", CellKind::kMeanSe},
               {"Success (Fail)", "success_fail", CellKind::kMeanSe},
               {"Failure (Succ)", "failure_succ", CellKind::kMeanSe}};
  TableSection s;
  s.quantile = table.quantile;
  s.title = "Detection time k̂ − k_human (s) at q = " + quantile_text(table.quantile);
  s.note = "mean ± standard error (videos where that detector fired / videos of the class)";
  s.latex_caption =
      "Difference in detection time ($\\hat{k} - k_{\\mathrm{human}}$), for each class given the "
      "model used. Results are evaluated at the " +
      percent_label(table.quantile) +
      "\\% quantile and presented as mean detection time in seconds $\\pm$ standard error (in "
      "parentheses: videos where that detector fired).";
  s.latex_label = "tab:detection_times";
  for (const auto& row : table.rows) {
    TableRow r = row_of(row.metric);
    using C = VideoClass;
    for (const MeanSe* m : {&row.ood_by[C::kSuccess], &row.ood_by[C::kFailure],
                            &row.other_by[C::kFailure], &row.other_by[C::kSuccess]})
      r.cells.push_back({*m});
    s.rows.push_back(r);
  }
  t.sections.push_back(s);
  return t;
}

// ---- AUROC ---------------------------------------------------------------------------------

TableModel auroc_model(const EvalReport& report) {
  TableModel t;
  t.kind = "auroc";
  t.json_kind = "wmfc-auroc";
  t.latex_comment = "AUROC table (booktabs, graphicx)";
  t.columns = {{"Succ: OOD", "success_vs_ood", CellKind::kNumber},
               {"Succ: Fail", "success_vs_failure", CellKind::kNumber},
               {"Succ: Fail+OOD", "success_vs_rest", CellKind::kNumber},
               {"Fail: OOD", "failure_vs_ood", CellKind::kNumber},
               {"Fail: Succ", "failure_vs_success", CellKind::kNumber},
               {"Fail: Succ+OOD", "failure_vs_rest", CellKind::kNumber}};
  TableSection s;
  s.title = "AUROC of the trajectory scores";
  s.note = "per model: its own class (negative) against the named classes (positive)";
  s.latex_caption =
      "AUROC of the trajectory scores: each model's own test class against the named classes.";
  s.latex_label = "tab:auroc";
  for (const auto& row : report.auroc) {
    TableRow r = row_of(row.metric);
    for (const auto& [c, a] : row.classes) {
      for (double v : {a.vs_ood, a.vs_other, a.vs_rest})
        r.cells.push_back({v});
    }
    s.rows.push_back(r);
  }
  t.sections.push_back(s);
  return t;
}

// ---- coverage ------------------------------------------------------------------------------

TableModel coverage_model(const EvalReport& report) {
  const bool one_sided = report.test == ScoreTest::kOneSided;
  TableModel t;
  t.kind = "coverage";
  t.json_kind = "wmfc-coverage";
  t.quantiles = TableModel::Quantiles::kPerQuantile;
  t.rule = ThresholdRule{QuantileMethod::kConformal, report.test};  // always the conformal η
  t.latex_comment = "coverage table (booktabs, graphicx)";
  for (VideoClass c : kModelClasses) {
    t.columns.push_back({std::string(abbreviation(c)) + " model on " + to_string(c), to_string(c),
                         CellKind::kCoverage});
    t.columns.push_back({"CP band", "", CellKind::kBand});
  }
  for (const auto& table : report.coverage) {
    TableSection s;
    s.quantile = table.quantile;
    s.title = "Empirical coverage at q = " + quantile_text(table.quantile);
    s.note = std::string("share of a model's own-class test videos inside its band (score <= η") +
             (one_sided ? ")" : " and minimum >= η_lo)") + ", against the CP band " +
             (one_sided ? "[q, q + 1/(n+1)]" : "[q, (1+q)/2 + 1/(n+1)]");
    s.latex_caption = "Empirical coverage of each model's own test class at the " +
                      percent_label(table.quantile) + "\\% quantile against the conformal band " +
                      (one_sided ? "$[q, q + 1/(n+1)]$." : "$[q, (1+q)/2 + 1/(n+1)]$.");
    s.latex_label = "tab:coverage-" + percent_label(table.quantile);
    for (const auto& row : table.rows) {
      TableRow r = row_of(row.metric);
      for (const auto& [c, cell] : row.classes)
        r.cells.insert(r.cells.end(), {{cell}, {cell}});  // coverage, then its band
      s.rows.push_back(r);
    }
    t.sections.push_back(s);
  }
  return t;
}

TableModel table_model(const EvalReport& report, ReportTable table) {
  switch (table) {
    case ReportTable::kAccuracy:
      return accuracy_model(report);
    case ReportTable::kDetectionTimes:
      return detection_model(report);
    case ReportTable::kAuroc:
      return auroc_model(report);
    case ReportTable::kCoverage:
      break;
  }
  return coverage_model(report);
}

const char* extension(TableFormat f) {
  switch (f) {
    case TableFormat::kMarkdown:
      return ".md";
    case TableFormat::kLatex:
      return ".tex";
    case TableFormat::kCsv:
      return ".csv";
    case TableFormat::kJson:
      break;
  }
  return ".json";
}

}  // namespace

const char* table_stem(ReportTable table) {
  switch (table) {
    case ReportTable::kAccuracy:
      return "accuracy";
    case ReportTable::kDetectionTimes:
      return "detection_times";
    case ReportTable::kAuroc:
      return "auroc";
    case ReportTable::kCoverage:
      break;
  }
  return "coverage";
}

std::string render_table(const EvalReport& report, ReportTable table, TableFormat format) {
  return table_text(table_model(report, table), format);
}
std::string report_tables_html(const EvalReport& report) {
  std::string out;
  for (ReportTable t : {ReportTable::kAccuracy, ReportTable::kDetectionTimes, ReportTable::kAuroc,
                        ReportTable::kCoverage}) {
    out += "<section class=\"table\" id=\"" + std::string(table_stem(t)) + "\">\n" +
           html_text(table_model(report, t)) + "</section>\n";
  }
  return out;
}

std::string report_markdown(const EvalReport& report) {
  std::int64_t undecided = 0;
  for (const auto& table : report.accuracy) {
    for (const auto& row : table.rows)
      undecided += row.undecided;
  }
  std::string out =
      "## wmfc evaluation: " + videos_text(report) + "; " + readout_text(report.readout) + "\n\n";
  for (ReportTable t : {ReportTable::kAccuracy, ReportTable::kDetectionTimes, ReportTable::kAuroc,
                        ReportTable::kCoverage}) {
    out += render_table(report, t, TableFormat::kMarkdown);
  }
  out += thresholds_markdown(report);
  out += "(0,0) decisions (inside both bands, " + undecided_wording(report.undecided_as) +
         "): " + std::to_string(undecided) +
         " over all metrics and quantiles; per table in column (0,0).\n";
  return out;
}

std::vector<fs::path> write_report(const EvalReport& report, const fs::path& folder) {
  std::vector<fs::path> files;
  for (ReportTable t : {ReportTable::kAccuracy, ReportTable::kDetectionTimes, ReportTable::kAuroc,
                        ReportTable::kCoverage}) {
    for (TableFormat f :
         {TableFormat::kMarkdown, TableFormat::kLatex, TableFormat::kCsv, TableFormat::kJson}) {
      const fs::path file = folder / (std::string(table_stem(t)) + extension(f));
      atomic_write_text(file, render_table(report, t, f));
      files.push_back(file);
    }
  }
  const fs::path summary = folder / "report.md";
  atomic_write_text(summary, report_markdown(report) + "\n" + verdict_markdown(report, folder));
  files.push_back(summary);
  return files;
}

}  // namespace wmfc

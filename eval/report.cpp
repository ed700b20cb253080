#include "eval/report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>

#include "calibration/scores.h"
#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/csv.h"
#include "eval/summary.h"

namespace wmfc {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;  // keys in the order written
using text::bold;
using text::dash;
using text::format;
using text::latex_escape;
using text::latex_tabular;
using text::markdown;
using text::percent_label;
using text::quantile_text;
using text::TextTable;

namespace {

// The threshold rule a table uses, for its caption (DESIGN §4 "Thresholds", "Beyond the paper").
std::string rule_text(QuantileMethod method, ScoreTest test, TableFormat f) {
  const bool latex = f == TableFormat::kLatex;
  const bool empirical = method == QuantileMethod::kEmpirical;
  if (test == ScoreTest::kOneSided) {
    if (empirical) {
      return latex ? "$\\eta$ is the $\\lceil nq \\rceil$-th smallest of the $n$ calibration "
                     "scores (empirical quantile, the paper's rule; $q = 1$ gives the maximum)"
                   : "η is the ⌈n·q⌉-th smallest of the n calibration scores (empirical "
                     "quantile, the paper's rule; q = 1 gives the maximum)";
    }
    return latex ? "$\\eta$ is the $\\lceil (n+1)q \\rceil$-th smallest of the $n$ calibration "
                   "scores (finite-sample conformal; $+\\infty$ when that rank exceeds $n$)"
                 : "η is the ⌈(n+1)·q⌉-th smallest of the n calibration scores (finite-sample "
                   "conformal; +∞ when that rank exceeds n)";
  }
  const std::string rank = empirical ? (latex ? "$\\lceil nq' \\rceil$" : "⌈n·q′⌉")
                                     : (latex ? "$\\lceil (n+1)q' \\rceil$" : "⌈(n+1)·q′⌉");
  const std::string rule =
      empirical
          ? "empirical quantile per tail, the paper's rule"
          : (latex ? "finite-sample conformal per tail; $\\pm\\infty$ when that rank exceeds $n$"
                   : "finite-sample conformal per tail; ±∞ when that rank exceeds n");
  return latex ? "two-sided: $\\eta$ is the " + rank +
                     "-th smallest of the $n$ calibration maxima and $\\eta_{\\mathrm{lo}}$ the " +
                     rank +
                     "-th largest of their minima, $q' = (1+q)/2$; a detector fires when its "
                     "running maximum exceeds $\\eta$ or its running minimum falls below "
                     "$\\eta_{\\mathrm{lo}}$ (" +
                     rule + ")"
               : "two-sided: η is the " + rank +
                     "-th smallest of the n calibration maxima and η_lo the " + rank +
                     "-th largest of their minima, q′ = (1+q)/2; a detector fires when its running "
                     "maximum exceeds η or its running minimum falls below η_lo (" +
                     rule + ")";
}

// Markdown: the line under a table's heading; LaTeX: a sentence for the caption.
std::string rule_line(QuantileMethod method, ScoreTest test, TableFormat f) {
  return f == TableFormat::kLatex ? " Thresholds: " + rule_text(method, test, f) + "."
                                  : "thresholds: " + rule_text(method, test, f) + "\n\n";
}

// The `rule`, `test` and `rule_text` fields of a table's JSON document.
void add_rule_json(json& doc, QuantileMethod method, ScoreTest test) {
  doc["rule"] = to_string(method);
  doc["test"] = to_string(test);
  doc["rule_text"] = rule_text(method, test, TableFormat::kJson);
}

std::string readout_text(ClassReadout r) {
  return r == ClassReadout::kAtDetection ? "class read at the detection time k̂"
                                         : "class read on the whole trajectory";
}

std::string label_of(const std::string& metric, TableFormat f) {
  const std::string label = metric_label(metric);
  return f == TableFormat::kLatex ? latex_escape(label) : label;
}

// ---- accuracy ------------------------------------------------------------------------------

const std::vector<std::string> kAccuracyHeader = {"Metric",      "OOD (Succ)",   "OOD (Fail)",
                                                  "OOD (Total)", "Fail (Total)", "Succ (Total)"};

std::vector<const Rate*> accuracy_rates(const AccuracyRow& r) {
  return {&r.ood_by_success, &r.ood_by_failure, &r.ood_total, &r.failure_total, &r.success_total};
}

TextTable accuracy_text(const AccuracyTable& table, TableFormat f) {
  TextTable t;
  t.header = kAccuracyHeader;
  if (f == TableFormat::kMarkdown) t.header.push_back("(0,0)");
  // The best value of each column in bold, as the paper marks its best metric; nothing in a
  // column where no metric is better than another (all equal, e.g. all 0).
  constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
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
    if (!(best[c] > worst[c])) best[c] = kNone;
  }
  for (const auto& row : table.rows) {
    std::vector<std::string> cells = {label_of(row.metric, f)};
    const auto rates = accuracy_rates(row);
    for (std::size_t c = 0; c < rates.size(); ++c) {
      const double p = rates[c]->percent();
      const std::string text = std::isnan(p) ? dash(f) : format("%.2f", p);
      cells.push_back(!std::isnan(p) && p == best[c] ? bold(text, f) : text);
    }
    if (f == TableFormat::kMarkdown) cells.push_back(std::to_string(row.undecided));
    t.rows.push_back(cells);
  }
  return t;
}

std::string videos_text(const EvalReport& r) {
  return std::to_string(r.videos_success) + " success, " + std::to_string(r.videos_failure) +
         " failure, " + std::to_string(r.videos_ood) + " OOD test videos";
}

json rate_json(const Rate& r) {
  return {{"percent", r.percent()}, {"hits", r.hits}, {"total", r.total}};
}

std::string accuracy_table(const EvalReport& report, TableFormat f) {
  std::string out;
  switch (f) {
    case TableFormat::kMarkdown:
      for (const auto& table : report.accuracy) {
        out += "### Accuracy (%) at q = " + quantile_text(table.quantile) + "\n\n" +
               rule_line(report.method, report.test, f) + markdown(accuracy_text(table, f)) + "\n";
      }
      return out;
    case TableFormat::kLatex:
      out =
          "% wmfc accuracy table (booktabs, subcaption)\n\\begin{table}[t]\n\\centering\n"
          "\\scriptsize\n\\renewcommand{\\arraystretch}{1.05}\n"
          "\\caption{Detection accuracy (\\%) of all three classes: success, known failure, and "
          "OOD, for each quantile (" +
          latex_escape(videos_text(report)) + "; " +
          (report.readout == ClassReadout::kAtDetection ? "class read at the detection time"
                                                        : "class read on the whole trajectory") +
          ")." + rule_line(report.method, report.test, f) + "}\n";
      for (std::size_t i = 0; i < report.accuracy.size(); ++i) {
        const auto& table = report.accuracy[i];
        if (i > 0) out += "\n\\vspace{0.35em}\n\n";
        out += "\\begin{subtable}{\\columnwidth}\n\\centering\n\\setlength\\tabcolsep{2pt}\n" +
               latex_tabular(accuracy_text(table, f)) + "\\caption{" +
               percent_label(table.quantile) + "\\% threshold}\n\\end{subtable}\n";
      }
      return out + "\\label{tab:accuracy}\n\\end{table}\n";
    case TableFormat::kCsv: {
      out = csv_header_comment("accuracy", kTablesFormatVersion);
      std::vector<std::string> header = {"quantile", "metric"};
      for (const char* c : {"ood_succ", "ood_fail", "ood_total", "fail_total", "succ_total"}) {
        for (const char* part : {"", "_hits", "_videos"})
          header.push_back(std::string(c) + part);
      }
      header.push_back("undecided");
      header.push_back("videos");
      header.push_back("rule");
      header.push_back("test");
      out += csv_row(header);
      for (const auto& table : report.accuracy) {
        for (const auto& row : table.rows) {
          std::vector<std::string> cells = {csv_number(table.quantile), row.metric};
          for (const Rate* r : accuracy_rates(row)) {
            cells.push_back(csv_number(r->percent()));
            cells.push_back(csv_integer(r->hits));
            cells.push_back(csv_integer(r->total));
          }
          cells.push_back(csv_integer(row.undecided));
          cells.push_back(csv_integer(row.videos));
          cells.push_back(to_string(report.method));
          cells.push_back(to_string(report.test));
          out += csv_row(cells);
        }
      }
      return out;
    }
    case TableFormat::kJson: {
      json tables = json::array();
      for (const auto& table : report.accuracy) {
        json rows = json::array();
        for (const auto& row : table.rows) {
          rows.push_back({{"metric", row.metric},
                          {"label", metric_label(row.metric)},
                          {"ood_succ", rate_json(row.ood_by_success)},
                          {"ood_fail", rate_json(row.ood_by_failure)},
                          {"ood_total", rate_json(row.ood_total)},
                          {"fail_total", rate_json(row.failure_total)},
                          {"succ_total", rate_json(row.success_total)},
                          {"undecided", row.undecided},
                          {"videos", row.videos}});
        }
        tables.push_back({{"quantile", table.quantile}, {"rows", rows}});
      }
      json doc = {{"format_version", kTablesFormatVersion},
                  {"kind", "wmfc-accuracy"},
                  {"readout", to_string(report.readout)},
                  {"videos",
                   {{"success", report.videos_success},
                    {"failure", report.videos_failure},
                    {"ood", report.videos_ood}}}};
      add_rule_json(doc, report.method, report.test);
      doc["tables"] = tables;
      return doc.dump(1) + "\n";
    }
  }
  return out;
}

// ---- detection times -----------------------------------------------------------------------

const std::vector<std::string> kDetectionHeader = {"Metric", "OOD (Succ)", "OOD (Fail)",
                                                   "Success (Fail)", "Failure (Succ)"};
const char* const kDetectionKeys[] = {"ood_succ", "ood_fail", "success_fail", "failure_succ"};

std::vector<const MeanSe*> detection_cells(const DetectionRow& r) {
  return {&r.ood_by_success, &r.ood_by_failure, &r.success_by_failure, &r.failure_by_success};
}

std::string mean_se_text(const MeanSe& m, TableFormat f) {
  if (m.count == 0) return dash(f);
  const bool latex = f == TableFormat::kLatex;
  std::string text = format("%.3f", m.mean);
  if (!std::isnan(m.se)) text += (latex ? " \\pm " : " ± ") + format("%.3f", m.se);
  if (latex) return "$" + text + "$ (" + std::to_string(m.count) + ")";
  return text + " (" + std::to_string(m.count) + "/" + std::to_string(m.total) + ")";
}

TextTable detection_text(const DetectionTable& table, TableFormat f) {
  TextTable t;
  t.header = kDetectionHeader;
  for (const auto& row : table.rows) {
    std::vector<std::string> cells = {label_of(row.metric, f)};
    for (const MeanSe* m : detection_cells(row))
      cells.push_back(mean_se_text(*m, f));
    t.rows.push_back(cells);
  }
  return t;
}

std::string detection_table(const EvalReport& report, TableFormat f) {
  const DetectionTable& table = report.detection;
  switch (f) {
    case TableFormat::kMarkdown:
      return "### Detection time k̂ − k_human (s) at q = " + quantile_text(table.quantile) +
             "\n\nmean ± standard error (videos where that detector fired / videos of the class)"
             "\n\n" +
             rule_line(report.method, report.test, f) + markdown(detection_text(table, f)) + "\n";
    case TableFormat::kLatex:
      return "% wmfc detection-time table (booktabs, graphicx)\n\\begin{table}[h!]\n\\centering\n"
             "\\caption{Difference in detection time ($\\hat{k} - k_{\\mathrm{human}}$), for each "
             "class given the model used. Results are evaluated at the " +
             percent_label(table.quantile) +
             "\\% quantile and presented as mean detection time in seconds $\\pm$ standard error "
             "(in parentheses: videos where that detector fired)." +
             rule_line(report.method, report.test, f) +
             "}\n"
             "\\resizebox{\\columnwidth}{!}{%\n" +
             latex_tabular(detection_text(table, f)) +
             "}\n\\label{tab:detection_times}\n\\end{table}\n";
    case TableFormat::kCsv: {
      std::string out = csv_header_comment("detection_times", kTablesFormatVersion);
      std::vector<std::string> header = {"quantile", "metric"};
      for (const char* key : kDetectionKeys) {
        for (const char* part : {"_mean", "_se", "_count", "_total"}) {
          header.push_back(std::string(key) + part);
        }
      }
      header.push_back("rule");
      header.push_back("test");
      out += csv_row(header);
      for (const auto& row : table.rows) {
        std::vector<std::string> cells = {csv_number(table.quantile), row.metric};
        for (const MeanSe* m : detection_cells(row)) {
          cells.push_back(csv_number(m->mean));
          cells.push_back(csv_number(m->se));
          cells.push_back(csv_integer(m->count));
          cells.push_back(csv_integer(m->total));
        }
        cells.push_back(to_string(report.method));
        cells.push_back(to_string(report.test));
        out += csv_row(cells);
      }
      return out;
    }
    case TableFormat::kJson: {
      json rows = json::array();
      for (const auto& row : table.rows) {
        json r = {{"metric", row.metric}, {"label", metric_label(row.metric)}};
        const auto cells = detection_cells(row);
        for (std::size_t i = 0; i < cells.size(); ++i) {
          r[kDetectionKeys[i]] = {{"mean", cells[i]->mean},
                                  {"se", cells[i]->se},
                                  {"count", cells[i]->count},
                                  {"total", cells[i]->total}};
        }
        rows.push_back(r);
      }
      json doc = {{"format_version", kTablesFormatVersion},
                  {"kind", "wmfc-detection-times"},
                  {"quantile", table.quantile},
                  {"unit", "seconds"}};
      add_rule_json(doc, report.method, report.test);
      doc["rows"] = rows;
      return doc.dump(1) + "\n";
    }
  }
  return {};
}

// ---- AUROC ---------------------------------------------------------------------------------

const std::vector<std::string> kAurocHeader = {"Metric",         "Succ: OOD", "Succ: Fail",
                                               "Succ: Fail+OOD", "Fail: OOD", "Fail: Succ",
                                               "Fail: Succ+OOD"};
const char* const kAurocKeys[] = {"success_vs_ood", "success_vs_failure", "success_vs_rest",
                                  "failure_vs_ood", "failure_vs_success", "failure_vs_rest"};

std::vector<double> auroc_values(const AurocRow& r) {
  return {r.success_vs_ood, r.success_vs_failure, r.success_vs_rest,
          r.failure_vs_ood, r.failure_vs_success, r.failure_vs_rest};
}

std::string auroc_table(const EvalReport& report, TableFormat f) {
  TextTable t;
  t.header = kAurocHeader;
  for (const auto& row : report.auroc) {
    std::vector<std::string> cells = {label_of(row.metric, f)};
    for (double v : auroc_values(row))
      cells.push_back(std::isnan(v) ? dash(f) : format("%.3f", v));
    t.rows.push_back(cells);
  }
  switch (f) {
    case TableFormat::kMarkdown:
      return "### AUROC of the trajectory scores\n\nper model: its own class (negative) against "
             "the named classes (positive)\n\n" +
             markdown(t) + "\n";
    case TableFormat::kLatex:
      return "% wmfc AUROC table (booktabs, graphicx)\n\\begin{table}[h!]\n\\centering\n"
             "\\caption{AUROC of the trajectory scores: each model's own test class against the "
             "named classes.}\n\\resizebox{\\columnwidth}{!}{%\n" +
             latex_tabular(t) + "}\n\\label{tab:auroc}\n\\end{table}\n";
    case TableFormat::kCsv: {
      std::string out = csv_header_comment("auroc", kTablesFormatVersion);
      std::vector<std::string> header = {"metric"};
      header.insert(header.end(), std::begin(kAurocKeys), std::end(kAurocKeys));
      out += csv_row(header);
      for (const auto& row : report.auroc) {
        std::vector<std::string> cells = {row.metric};
        for (double v : auroc_values(row))
          cells.push_back(csv_number(v));
        out += csv_row(cells);
      }
      return out;
    }
    case TableFormat::kJson: {
      json rows = json::array();
      for (const auto& row : report.auroc) {
        json r = {{"metric", row.metric}, {"label", metric_label(row.metric)}};
        const auto values = auroc_values(row);
        for (std::size_t i = 0; i < values.size(); ++i)
          r[kAurocKeys[i]] = values[i];
        rows.push_back(r);
      }
      return json{{"format_version", kTablesFormatVersion}, {"kind", "wmfc-auroc"}, {"rows", rows}}
                 .dump(1) +
             "\n";
    }
  }
  return {};
}

// ---- coverage ------------------------------------------------------------------------------

std::string coverage_text(const CoverageCell& c, TableFormat f) {
  if (c.total == 0) return dash(f);
  return format("%.3f", c.coverage()) + " (" + std::to_string(c.covered) + "/" +
         std::to_string(c.total) + ")";
}

std::string band_text(const CoverageCell& c, TableFormat f) {
  const std::string band =
      "[" + format("%.3f", c.band_low) + ", " + format("%.3f", c.band_high) + "]";
  if (c.total == 0) return band;
  return band + " " +
         (c.inside() ? "inside" : (f == TableFormat::kLatex ? "\\textbf{outside}" : "**outside**"));
}

json coverage_json(const CoverageCell& c) {
  return {{"coverage", c.coverage()}, {"covered", c.covered},
          {"total", c.total},         {"n_calibration", c.n_calibration},
          {"band_low", c.band_low},   {"band_high", c.band_high},
          {"inside", c.inside()}};
}

TextTable coverage_table_text(const CoverageTable& table, TableFormat f) {
  TextTable t;
  t.header = {"Metric", "Succ model on success", "CP band", "Fail model on failure", "CP band"};
  for (const auto& row : table.rows) {
    t.rows.push_back({label_of(row.metric, f), coverage_text(row.success, f),
                      band_text(row.success, f), coverage_text(row.failure, f),
                      band_text(row.failure, f)});
  }
  return t;
}

std::string coverage_table(const EvalReport& report, TableFormat f) {
  const bool one_sided = report.test == ScoreTest::kOneSided;
  std::string out;
  switch (f) {
    case TableFormat::kMarkdown:
      for (const auto& table : report.coverage) {
        out += "### Empirical coverage at q = " + quantile_text(table.quantile) +
               "\n\nshare of a model's own-class test videos inside its band (score <= η" +
               (one_sided ? ")" : " and minimum >= η_lo)") + ", against the CP band " +
               (one_sided ? "[q, q + 1/(n+1)]" : "[q, (1+q)/2 + 1/(n+1)]") + "\n\n" +
               rule_line(QuantileMethod::kConformal, report.test, f) +
               markdown(coverage_table_text(table, f)) + "\n";
      }
      return out;
    case TableFormat::kLatex:
      for (const auto& table : report.coverage) {
        out +=
            "% wmfc coverage table (booktabs, graphicx)\n\\begin{table}[h!]\n\\centering\n"
            "\\caption{Empirical coverage of each model's own test class at the " +
            percent_label(table.quantile) + "\\% quantile against the conformal band " +
            (one_sided ? "$[q, q + 1/(n+1)]$." : "$[q, (1+q)/2 + 1/(n+1)]$.") +
            rule_line(QuantileMethod::kConformal, report.test, f) +
            "}\n"
            "\\resizebox{\\columnwidth}{!}{%\n" +
            latex_tabular(coverage_table_text(table, f)) + "}\n\\label{tab:coverage-" +
            percent_label(table.quantile) + "}\n\\end{table}\n";
      }
      return out;
    case TableFormat::kCsv: {
      out = csv_header_comment("coverage", kTablesFormatVersion);
      std::vector<std::string> header = {"quantile", "metric"};
      for (const char* model : {"success", "failure"}) {
        for (const char* part : {"_coverage", "_covered", "_total", "_n_calibration", "_band_low",
                                 "_band_high", "_inside"}) {
          header.push_back(std::string(model) + part);
        }
      }
      header.push_back("rule");
      header.push_back("test");
      out += csv_row(header);
      for (const auto& table : report.coverage) {
        for (const auto& row : table.rows) {
          std::vector<std::string> cells = {csv_number(table.quantile), row.metric};
          for (const CoverageCell* c : {&row.success, &row.failure}) {
            cells.insert(cells.end(),
                         {csv_number(c->coverage()), csv_integer(c->covered), csv_integer(c->total),
                          csv_integer(c->n_calibration), csv_number(c->band_low),
                          csv_number(c->band_high), c->inside() ? "1" : "0"});
          }
          cells.push_back(to_string(QuantileMethod::kConformal));
          cells.push_back(to_string(report.test));
          out += csv_row(cells);
        }
      }
      return out;
    }
    case TableFormat::kJson: {
      json tables = json::array();
      for (const auto& table : report.coverage) {
        json rows = json::array();
        for (const auto& row : table.rows) {
          rows.push_back({{"metric", row.metric},
                          {"label", metric_label(row.metric)},
                          {"success", coverage_json(row.success)},
                          {"failure", coverage_json(row.failure)}});
        }
        tables.push_back({{"quantile", table.quantile}, {"rows", rows}});
      }
      json doc = {{"format_version", kTablesFormatVersion}, {"kind", "wmfc-coverage"}};
      add_rule_json(doc, QuantileMethod::kConformal, report.test);
      doc["tables"] = tables;
      return doc.dump(1) + "\n";
    }
  }
  return out;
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
  switch (table) {
    case ReportTable::kAccuracy:
      return accuracy_table(report, format);
    case ReportTable::kDetectionTimes:
      return detection_table(report, format);
    case ReportTable::kAuroc:
      return auroc_table(report, format);
    case ReportTable::kCoverage:
      break;
  }
  return coverage_table(report, format);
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
  out += "(0,0) decisions (inside both bands, labelled by the larger conformal p-value): " +
         std::to_string(undecided) +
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

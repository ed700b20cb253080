#include "eval/report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include "calibration/scores.h"
#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/csv.h"

namespace wmfc {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;  // keys in the order written

namespace {

// ---- per_video.csv -------------------------------------------------------------------------

const std::vector<std::string> kPerVideoColumns = {"id",
                                                   "class",
                                                   "scenario",
                                                   "fps",
                                                   "onset_s",
                                                   "metric",
                                                   "quantile",
                                                   "method",
                                                   "pairs",
                                                   "n_success",
                                                   "n_failure",
                                                   "eta_success",
                                                   "eta_failure",
                                                   "score_success",
                                                   "score_failure",
                                                   "p_success",
                                                   "p_failure",
                                                   "t_success_s",
                                                   "t_failure_s",
                                                   "k_hat_s",
                                                   "k_hat_frame",
                                                   "decision_at_detection",
                                                   "decision_at_end",
                                                   "undecided"};

VideoClass class_field(const CsvDocument& doc, std::size_t row, std::size_t col) {
  const auto c = parse_video_class(doc.rows[row][col]);
  if (!c) doc.fail(row, col, "expected success|failure|ood, got '" + doc.rows[row][col] + "'");
  return *c;
}

// ---- number formatting for tables ------------------------------------------------------------

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), pattern, value);
  return buffer;
}

// 0.9 → "90", 0.975 → "97.5"
std::string percent_label(double q) {
  return format("%.4g", 100.0 * q);
}
std::string quantile_text(double q) {
  return format("%.2f", q);
}

std::string dash(TableFormat f) {
  return f == TableFormat::kLatex ? "--" : "–";
}

std::string bold(const std::string& text, TableFormat f) {
  return f == TableFormat::kLatex ? "\\textbf{" + text + "}" : "**" + text + "**";
}

std::string latex_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '%' || c == '&' || c == '_' || c == '#' || c == '$') out += '\\';
    out += c;
  }
  return out;
}

std::string readout_text(ClassReadout r) {
  return r == ClassReadout::kAtDetection ? "class read at the detection time k̂"
                                         : "class read on the whole trajectory";
}

// ---- a rendered table: header + cells, turned into Markdown or a LaTeX tabular -------------

struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

std::string markdown(const TextTable& t) {
  std::vector<std::size_t> width(t.header.size(), 3);
  // Display width in code points (labels and cells hold a few multi-byte signs such as ±).
  auto length = [](const std::string& s) {
    return static_cast<std::size_t>(
        std::count_if(s.begin(), s.end(), [](char c) { return (c & 0xC0) != 0x80; }));
  };
  for (std::size_t i = 0; i < t.header.size(); ++i)
    width[i] = std::max(width[i], length(t.header[i]));
  for (const auto& row : t.rows) {
    for (std::size_t i = 0; i < row.size(); ++i)
      width[i] = std::max(width[i], length(row[i]));
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out = "|";
    for (std::size_t i = 0; i < cells.size(); ++i) {
      out += " " + cells[i] + std::string(width[i] - length(cells[i]), ' ') + " |";
    }
    return out + "\n";
  };
  std::string out = line(t.header) + "|";
  for (std::size_t i = 0; i < width.size(); ++i) {  // first column left-, numbers right-aligned
    out += i == 0 ? " " + std::string(width[i], '-') + " |"
                  : " " + std::string(width[i] - 1, '-') + ": |";
  }
  out += "\n";
  for (const auto& row : t.rows)
    out += line(row);
  return out;
}

std::string latex_tabular(const TextTable& t) {
  std::string out = "\\begin{tabular}{@{}l" + std::string(t.header.size() - 1, 'c') + "@{}}\n";
  auto line = [](const std::vector<std::string>& cells) {
    std::string s;
    for (std::size_t i = 0; i < cells.size(); ++i)
      s += (i ? " & " : "") + cells[i];
    return s + " \\\\\n";
  };
  out += "\\toprule\n" + line(t.header) + "\\midrule\n";
  for (const auto& row : t.rows)
    out += line(row);
  return out + "\\bottomrule\n\\end{tabular}\n";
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
  // The best value of each column in bold, as the paper marks its best metric.
  std::vector<double> best(5, -1.0);
  for (const auto& row : table.rows) {
    const auto rates = accuracy_rates(row);
    for (std::size_t c = 0; c < rates.size(); ++c) {
      if (!std::isnan(rates[c]->percent())) best[c] = std::max(best[c], rates[c]->percent());
    }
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
               markdown(accuracy_text(table, f)) + "\n";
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
          ").}\n";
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
      return json{{"format_version", kTablesFormatVersion},
                  {"kind", "wmfc-accuracy"},
                  {"readout", to_string(report.readout)},
                  {"videos",
                   {{"success", report.videos_success},
                    {"failure", report.videos_failure},
                    {"ood", report.videos_ood}}},
                  {"tables", tables}}
                 .dump(1) +
             "\n";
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
             markdown(detection_text(table, f)) + "\n";
    case TableFormat::kLatex:
      return "% wmfc detection-time table (booktabs, graphicx)\n\\begin{table}[h!]\n\\centering\n"
             "\\caption{Difference in detection time ($\\hat{k} - k_{\\mathrm{human}}$), for each "
             "class given the model used. Results are evaluated at the " +
             percent_label(table.quantile) +
             "\\% quantile and presented as mean detection time in seconds $\\pm$ standard error "
             "(in parentheses: videos where that detector fired).}\n"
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
      out += csv_row(header);
      for (const auto& row : table.rows) {
        std::vector<std::string> cells = {csv_number(table.quantile), row.metric};
        for (const MeanSe* m : detection_cells(row)) {
          cells.push_back(csv_number(m->mean));
          cells.push_back(csv_number(m->se));
          cells.push_back(csv_integer(m->count));
          cells.push_back(csv_integer(m->total));
        }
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
      return json{{"format_version", kTablesFormatVersion},
                  {"kind", "wmfc-detection-times"},
                  {"quantile", table.quantile},
                  {"unit", "seconds"},
                  {"rows", rows}}
                 .dump(1) +
             "\n";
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
  std::string out;
  switch (f) {
    case TableFormat::kMarkdown:
      for (const auto& table : report.coverage) {
        out += "### Empirical coverage at q = " + quantile_text(table.quantile) +
               "\n\nshare of a model's own-class test videos with score <= η, against the CP band "
               "[q, q + 1/(n+1)]\n\n" +
               markdown(coverage_table_text(table, f)) + "\n";
      }
      return out;
    case TableFormat::kLatex:
      for (const auto& table : report.coverage) {
        out +=
            "% wmfc coverage table (booktabs, graphicx)\n\\begin{table}[h!]\n\\centering\n"
            "\\caption{Empirical coverage of each model's own test class at the " +
            percent_label(table.quantile) +
            "\\% quantile against the conformal band $[q, q + 1/(n+1)]$.}\n"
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
      return json{{"format_version", kTablesFormatVersion},
                  {"kind", "wmfc-coverage"},
                  {"tables", tables}}
                 .dump(1) +
             "\n";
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

void write_per_video_csv(const fs::path& file, const std::vector<PerVideoRow>& rows) {
  std::string out =
      csv_header_comment("per_video", kPerVideoFormatVersion) + csv_row(kPerVideoColumns);
  for (const auto& r : rows) {
    out += csv_row({r.id,
                    to_string(r.video_class),
                    r.scenario,
                    csv_number(r.fps),
                    csv_number(r.onset_s),
                    r.metric,
                    csv_number(r.quantile),
                    to_string(r.method),
                    csv_integer(r.pairs),
                    csv_integer(r.n_success),
                    csv_integer(r.n_failure),
                    csv_number(r.eta_success),
                    csv_number(r.eta_failure),
                    csv_number(r.score_success),
                    csv_number(r.score_failure),
                    csv_number(r.p_success),
                    csv_number(r.p_failure),
                    csv_number(r.t_success_s),
                    csv_number(r.t_failure_s),
                    csv_number(r.k_hat_s),
                    csv_integer(r.k_hat_frame),
                    to_string(r.decision_at_detection),
                    to_string(r.decision_at_end),
                    r.undecided ? "1" : "0"});
  }
  atomic_write_text(file, out);
}

std::vector<PerVideoRow> read_per_video_csv(const fs::path& file) {
  const CsvDocument doc = read_csv(file, "per_video", kPerVideoFormatVersion);
  std::vector<std::size_t> col;
  for (const auto& name : kPerVideoColumns)
    col.push_back(doc.column(name));
  std::vector<PerVideoRow> rows;
  for (std::size_t i = 0; i < doc.rows.size(); ++i) {
    const auto& f = doc.rows[i];
    std::size_t c = 0;
    PerVideoRow r;
    r.id = f[col[c++]];
    r.video_class = class_field(doc, i, col[c++]);
    r.scenario = f[col[c++]];
    r.fps = doc.number(i, col[c++]);
    r.onset_s = doc.number(i, col[c++]);
    r.metric = f[col[c++]];
    r.quantile = doc.number(i, col[c++]);
    const auto method = parse_quantile_method(f[col[c]]);
    if (!method) doc.fail(i, col[c], "expected conformal|empirical, got '" + f[col[c]] + "'");
    r.method = *method;
    ++c;
    r.pairs = doc.integer(i, col[c++]);
    r.n_success = doc.integer(i, col[c++]);
    r.n_failure = doc.integer(i, col[c++]);
    r.eta_success = doc.number(i, col[c++]);
    r.eta_failure = doc.number(i, col[c++]);
    r.score_success = doc.number(i, col[c++]);
    r.score_failure = doc.number(i, col[c++]);
    r.p_success = doc.number(i, col[c++]);
    r.p_failure = doc.number(i, col[c++]);
    r.t_success_s = doc.number(i, col[c++]);
    r.t_failure_s = doc.number(i, col[c++]);
    r.k_hat_s = doc.number(i, col[c++]);
    r.k_hat_frame = doc.integer(i, col[c++]);
    r.decision_at_detection = class_field(doc, i, col[c++]);
    r.decision_at_end = class_field(doc, i, col[c++]);
    const std::string& undecided = f[col[c]];
    if (undecided != "0" && undecided != "1")
      doc.fail(i, col[c], "expected 0 or 1, got '" + undecided + "'");
    r.undecided = undecided == "1";
    for (double v : {r.eta_success, r.eta_failure, r.score_success, r.score_failure}) {
      if (std::isnan(v)) {
        throw DataError(file.string() + ":" + std::to_string(doc.lines[i]) +
                        ": thresholds and scores must be numbers (inf allowed for thresholds)");
      }
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

EvalReport tables_from_per_video_csv(const fs::path& file, const TableOptions& options) {
  try {
    return build_report(read_per_video_csv(file), options);
  } catch (const DataError& e) {
    const std::string what = e.what();
    if (what.rfind(file.string(), 0) == 0) throw;
    throw DataError(file.string() + ": " + what);
  }
}

void append_frame_scores(std::vector<FrameScoreRow>& rows, const ManifestEntry& video,
                         const std::string& metric, VideoClass model,
                         const std::vector<double>& pair_scores, const PairTiming& timing) {
  for (std::size_t t = 0; t < pair_scores.size(); ++t) {
    const auto pair = static_cast<std::int64_t>(t);
    rows.push_back({video.id, video.video_class, metric, model, pair, timing.frame_of_pair(pair),
                    timing.seconds_of_pair(pair), pair_scores[t]});
  }
}

void write_frame_scores_csv(const fs::path& file, const std::vector<FrameScoreRow>& rows) {
  std::string out = csv_header_comment("frame_scores", kFrameScoresFormatVersion) +
                    csv_row({"id", "class", "metric", "model", "pair", "frame", "time_s", "score"});
  for (const auto& r : rows) {
    out +=
        csv_row({r.id, to_string(r.video_class), r.metric, to_string(r.model), csv_integer(r.pair),
                 csv_integer(r.frame), csv_number(r.seconds), csv_number(r.score)});
  }
  atomic_write_text(file, out);
}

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
  atomic_write_text(summary, report_markdown(report));
  files.push_back(summary);
  return files;
}

}  // namespace wmfc

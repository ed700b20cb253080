// The four writers of a TableModel (eval/table_model.h).
#include "eval/table_model.h"

#include <cmath>

#include "eval/csv.h"
#include "eval/report.h"

namespace wmfc {
using json = nlohmann::ordered_json;  // keys in the order written
using text::bold;
using text::dash;
using text::format;

namespace {

// The threshold rule in words (DESIGN §4 "Thresholds", "Beyond the paper"): LaTeX maths for a
// caption, Unicode otherwise.
std::string rule_text(const ThresholdRule& r, TableFormat f) {
  const bool latex = f == TableFormat::kLatex;
  const bool empirical = r.method == QuantileMethod::kEmpirical;
  if (r.test == ScoreTest::kOneSided) {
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

// ---- Markdown and LaTeX cells --------------------------------------------------------------

std::string mean_se_text(const MeanSe& m, TableFormat f) {
  if (m.count == 0) return dash(f);
  const bool latex = f == TableFormat::kLatex;
  std::string text = format("%.3f", m.mean);
  if (!std::isnan(m.se)) text += (latex ? " \\pm " : " ± ") + format("%.3f", m.se);
  if (latex) return "$" + text + "$ (" + std::to_string(m.count) + ")";
  return text + " (" + std::to_string(m.count) + "/" + std::to_string(m.total) + ")";
}

std::string coverage_text(const CoverageCell& c, TableFormat f) {
  if (c.total == 0) return dash(f);
  return format("%.3f", c.coverage()) + " (" + std::to_string(c.covered) + "/" +
         std::to_string(c.total) + ")";
}

std::string band_text(const CoverageCell& c, TableFormat f) {
  const std::string band =
      "[" + format("%.3f", c.band_low) + ", " + format("%.3f", c.band_high) + "]";
  if (c.total == 0) return band;
  return band + " " + (c.inside() ? "inside" : bold("outside", f));
}

std::string cell_text(CellKind kind, const TableCell& cell, TableFormat f) {
  std::string text;
  switch (kind) {
    case CellKind::kCount:
      text = std::to_string(std::get<std::int64_t>(cell.value));
      break;
    case CellKind::kNumber: {
      const double v = std::get<double>(cell.value);
      text = std::isnan(v) ? dash(f) : format("%.3f", v);
      break;
    }
    case CellKind::kRate: {
      const double p = std::get<Rate>(cell.value).percent();
      text = std::isnan(p) ? dash(f) : format("%.2f", p);
      break;
    }
    case CellKind::kMeanSe:
      text = mean_se_text(std::get<MeanSe>(cell.value), f);
      break;
    case CellKind::kCoverage:
      text = coverage_text(std::get<CoverageCell>(cell.value), f);
      break;
    case CellKind::kBand:
      text = band_text(std::get<CoverageCell>(cell.value), f);
      break;
  }
  return cell.best ? bold(text, f) : text;
}

bool shown(const TableColumn& c, TableFormat f) {
  return !c.header.empty() && (c.latex || f != TableFormat::kLatex);
}

// One section's grid for text::markdown or text::latex_tabular.
text::TextTable grid(const TableModel& t, const TableSection& s, TableFormat f) {
  text::TextTable g;
  g.header = {"Metric"};
  for (const TableColumn& c : t.columns) {
    if (shown(c, f)) g.header.push_back(c.header);
  }
  for (const TableRow& row : s.rows) {
    std::vector<std::string> cells = {f == TableFormat::kLatex ? text::latex_escape(row.label)
                                                               : row.label};
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      if (shown(t.columns[i], f)) cells.push_back(cell_text(t.columns[i].kind, row.cells[i], f));
    }
    g.rows.push_back(cells);
  }
  return g;
}

// ---- CSV and JSON fields -------------------------------------------------------------------

// The fields a column of each kind holds: JSON members of an object under the column's key and
// CSV columns named key + suffix; a single field with no JSON name is the key's value itself.
struct FieldName {
  const char* json_key;
  const char* csv_suffix;
};

const std::vector<FieldName>& field_names(CellKind kind) {
  static const std::vector<FieldName> kScalar = {{"", ""}};
  static const std::vector<FieldName> kRateFields = {
      {"percent", ""}, {"hits", "_hits"}, {"total", "_videos"}};
  static const std::vector<FieldName> kMeanSeFields = {
      {"mean", "_mean"}, {"se", "_se"}, {"count", "_count"}, {"total", "_total"}};
  static const std::vector<FieldName> kCoverageFields = {
      {"coverage", "_coverage"}, {"covered", "_covered"},
      {"total", "_total"},       {"n_calibration", "_n_calibration"},
      {"band_low", "_band_low"}, {"band_high", "_band_high"},
      {"inside", "_inside"}};
  static const std::vector<FieldName> kNoFields;
  switch (kind) {
    case CellKind::kCount:
    case CellKind::kNumber:
      return kScalar;
    case CellKind::kRate:
      return kRateFields;
    case CellKind::kMeanSe:
      return kMeanSeFields;
    case CellKind::kCoverage:
      return kCoverageFields;
    case CellKind::kBand:
      break;
  }
  return kNoFields;
}

using FieldValue = std::variant<double, std::int64_t, bool>;

// The values of a cell's fields, in the order of field_names.
std::vector<FieldValue> field_values(const TableCell& cell) {
  struct Values {
    std::vector<FieldValue> operator()(std::int64_t n) const { return {n}; }
    std::vector<FieldValue> operator()(double v) const { return {v}; }
    std::vector<FieldValue> operator()(const Rate& r) const {
      return {r.percent(), r.hits, r.total};
    }
    std::vector<FieldValue> operator()(const MeanSe& m) const {
      return {m.mean, m.se, m.count, m.total};
    }
    std::vector<FieldValue> operator()(const CoverageCell& c) const {
      return {c.coverage(), c.covered,   c.total,   c.n_calibration,
              c.band_low,   c.band_high, c.inside()};
    }
  };
  return std::visit(Values{}, cell.value);
}

std::string csv_value(const FieldValue& v) {
  if (const auto* x = std::get_if<double>(&v)) return csv_number(*x);
  if (const auto* n = std::get_if<std::int64_t>(&v)) return csv_integer(*n);
  return std::get<bool>(v) ? "1" : "0";
}

json json_value(const FieldValue& v) {
  return std::visit([](auto x) { return json(x); }, v);
}

json row_json(const TableModel& t, const TableRow& row) {
  json r = {{"metric", row.metric}, {"label", row.label}};
  for (std::size_t i = 0; i < t.columns.size(); ++i) {
    const TableColumn& c = t.columns[i];
    if (c.key.empty()) continue;
    const auto& names = field_names(c.kind);
    const auto values = field_values(row.cells[i]);
    if (names.size() == 1 && *names[0].json_key == '\0') {
      r[c.key] = json_value(values[0]);
      continue;
    }
    json fields = json::object();
    for (std::size_t k = 0; k < names.size(); ++k)
      fields[names[k].json_key] = json_value(values[k]);
    r[c.key] = fields;
  }
  return r;
}

}  // namespace

// ---- the writers ---------------------------------------------------------------------------

std::string markdown_text(const TableModel& t) {
  std::string out;
  for (const TableSection& s : t.sections) {
    out += "### " + s.title + "\n\n";
    if (!s.note.empty()) out += s.note + "\n\n";
    if (t.rule) out += "thresholds: " + rule_text(*t.rule, TableFormat::kMarkdown) + "\n\n";
    out += text::markdown(grid(t, s, TableFormat::kMarkdown)) + "\n";
  }
  return out;
}

std::string latex_text(const TableModel& t) {
  const std::string comment = "% wmfc " + t.latex_comment + "\n";
  const std::string rule =
      t.rule ? " Thresholds: " + rule_text(*t.rule, TableFormat::kLatex) + "." : "";
  std::string out;
  if (!t.latex_subtables) {
    for (const TableSection& s : t.sections) {
      out += comment + "\\begin{table}[h!]\n\\centering\n\\caption{" + s.latex_caption + rule +
             "}\n\\resizebox{\\columnwidth}{!}{%\n" +
             text::latex_tabular(grid(t, s, TableFormat::kLatex)) + "}\n\\label{" + s.latex_label +
             "}\n\\end{table}\n";
    }
    return out;
  }
  out = comment +
        "\\begin{table}[t]\n\\centering\n\\scriptsize\n\\renewcommand{\\arraystretch}{1.05}\n"
        "\\caption{" +
        t.latex_caption + rule + "}\n";
  for (std::size_t i = 0; i < t.sections.size(); ++i) {
    if (i > 0) out += "\n\\vspace{0.35em}\n\n";
    out += "\\begin{subtable}{\\columnwidth}\n\\centering\n\\setlength\\tabcolsep{2pt}\n" +
           text::latex_tabular(grid(t, t.sections[i], TableFormat::kLatex)) + "\\caption{" +
           t.sections[i].latex_caption + "}\n\\end{subtable}\n";
  }
  return out + "\\label{" + t.latex_label + "}\n\\end{table}\n";
}

std::string csv_text(const TableModel& t) {
  const bool quantile = t.quantiles != TableModel::Quantiles::kNone;
  std::vector<std::string> header;
  if (quantile) header.push_back("quantile");
  header.push_back("metric");
  for (const TableColumn& c : t.columns) {
    if (c.key.empty()) continue;
    for (const FieldName& name : field_names(c.kind))
      header.push_back(c.key + name.csv_suffix);
  }
  if (t.rule) header.insert(header.end(), {"rule", "test"});
  std::string out = csv_header_comment(t.kind, kTablesFormatVersion) + csv_row(header);
  for (const TableSection& s : t.sections) {
    for (const TableRow& row : s.rows) {
      std::vector<std::string> cells;
      if (quantile) cells.push_back(csv_number(s.quantile));
      cells.push_back(row.metric);
      for (std::size_t i = 0; i < t.columns.size(); ++i) {
        if (t.columns[i].key.empty()) continue;
        for (const FieldValue& v : field_values(row.cells[i]))
          cells.push_back(csv_value(v));
      }
      if (t.rule) cells.insert(cells.end(), {to_string(t.rule->method), to_string(t.rule->test)});
      out += csv_row(cells);
    }
  }
  return out;
}

std::string json_text(const TableModel& t) {
  json doc = {{"format_version", kTablesFormatVersion}, {"kind", t.json_kind}};
  for (const auto& [key, value] : t.json_fields.items())
    doc[key] = value;
  if (t.rule) {
    doc["rule"] = to_string(t.rule->method);
    doc["test"] = to_string(t.rule->test);
    doc["rule_text"] = rule_text(*t.rule, TableFormat::kJson);
  }
  const auto rows_of = [&](const TableSection& s) {
    json rows = json::array();
    for (const TableRow& row : s.rows)
      rows.push_back(row_json(t, row));
    return rows;
  };
  if (t.quantiles == TableModel::Quantiles::kPerQuantile) {
    json tables = json::array();
    for (const TableSection& s : t.sections)
      tables.push_back({{"quantile", s.quantile}, {"rows", rows_of(s)}});
    doc["tables"] = tables;
  } else {
    json rows = json::array();
    for (const TableSection& s : t.sections) {
      for (const json& r : rows_of(s))
        rows.push_back(r);
    }
    doc["rows"] = rows;
  }
  return doc.dump(1) + "\n";
}

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string html_text(const TableModel& t) {
  std::string out;
  for (const TableSection& s : t.sections) {
    const bool quantile = t.quantiles != TableModel::Quantiles::kNone;
    out += "<h3>" + html_escape(s.title) + "</h3>\n";
    if (!s.note.empty()) out += "<p class=\"note\">" + html_escape(s.note) + "</p>\n";
    if (t.rule) {
      out += "<p class=\"note\">thresholds: " +
             html_escape(rule_text(*t.rule, TableFormat::kMarkdown)) + "</p>\n";
    }
    out += "<table class=\"wmfc-table\" data-table=\"" + html_escape(t.kind) + "\"" +
           (quantile ? " data-quantile=\"" + csv_number(s.quantile) + "\"" : "") +
           ">\n<thead><tr><th>Metric</th>";
    for (const TableColumn& c : t.columns) {
      if (shown(c, TableFormat::kMarkdown)) out += "<th>" + html_escape(c.header) + "</th>";
    }
    out += "</tr></thead>\n<tbody>\n";
    for (const TableRow& row : s.rows) {
      out += "<tr data-metric=\"" + html_escape(row.metric) + "\"><td>" + html_escape(row.label) +
             "</td>";
      for (std::size_t i = 0; i < t.columns.size(); ++i) {
        const TableColumn& c = t.columns[i];
        if (!shown(c, TableFormat::kMarkdown)) continue;
        TableCell plain = row.cells[i];
        plain.best = false;
        const std::string text = html_escape(cell_text(c.kind, plain, TableFormat::kMarkdown));
        // data-key: the JSON member the cell shows (none for the band beside a coverage cell).
        out += "<td" + (c.key.empty() ? std::string() : " data-key=\"" + html_escape(c.key) + "\"") +
               (row.cells[i].best ? " class=\"best\"><strong>" + text + "</strong>"
                                  : ">" + text) +
               "</td>";
      }
      out += "</tr>\n";
    }
    out += "</tbody>\n</table>\n";
  }
  return out;
}

std::string table_text(const TableModel& t, TableFormat f) {
  switch (f) {
    case TableFormat::kMarkdown:
      return markdown_text(t);
    case TableFormat::kLatex:
      return latex_text(t);
    case TableFormat::kCsv:
      return csv_text(t);
    case TableFormat::kJson:
      break;
  }
  return json_text(t);
}

}  // namespace wmfc

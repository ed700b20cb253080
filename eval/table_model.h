// One report table described once (eval/report.cpp builds one per table) and written in each
// format by one writer that walks any table: Markdown sections, a booktabs LaTeX float, CSV rows
// and a JSON document (kTablesFormatVersion). A table is a list of sections (one per quantile, or
// one), each with rows of typed cells under the table's columns; the cell kind decides what each
// format shows of a value and which fields the CSV and JSON hold.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "calibration/conformal.h"
#include "eval/tables.h"
#include "eval/text_table.h"

namespace wmfc {

enum class CellKind {
  kCount,     // an integer
  kNumber,    // three decimals; NaN: a dash
  kRate,      // Rate::percent with two decimals (a dash for no videos); CSV/JSON hits and total
  kMeanSe,    // mean ± se (count/total); a dash where the detector never fired
  kCoverage,  // CoverageCell: coverage (covered/total), and every field in CSV/JSON
  kBand,      // the same cell's band [low, high] and inside/outside, in Markdown and LaTeX only
};

// `value` holds std::int64_t (kCount), double (kNumber), Rate, MeanSe or CoverageCell (kCoverage,
// kBand), as the column's kind says.
struct TableCell {
  std::variant<std::int64_t, double, Rate, MeanSe, CoverageCell> value;
  bool best = false;  // in bold: the best value of its column, as the paper marks it
};

struct TableColumn {
  std::string header;  // Markdown and LaTeX; empty: in CSV and JSON only
  std::string key;     // JSON member and CSV column (or column prefix); empty: not in them
  CellKind kind = CellKind::kNumber;
  bool latex = true;  // false: Markdown only
};

struct TableRow {
  std::string metric;            // CSV and JSON `metric`
  std::string label;             // first column of Markdown and LaTeX (escaped there), JSON `label`
  std::vector<TableCell> cells;  // one per TableModel::columns
};

struct TableSection {
  double quantile = 0.0;  // unused where TableModel::quantiles is kNone
  std::string title;      // Markdown "### <title>"
  std::string note;       // Markdown line under the title; may be empty
  // A float per section: its caption (the rule's sentence follows) and label; with
  // TableModel::latex_subtables, the subtable's caption (no label).
  std::string latex_caption;
  std::string latex_label;
  std::vector<TableRow> rows;
};

struct ThresholdRule {
  QuantileMethod method = QuantileMethod::kEmpirical;
  ScoreTest test = ScoreTest::kOneSided;
};

struct TableModel {
  enum class Quantiles {
    kNone,         // no quantile: one section, JSON "rows"
    kOne,          // one section at a quantile: a CSV `quantile` column, JSON "rows"
    kPerQuantile,  // a section per quantile: a CSV `quantile` column, JSON "tables"
  };
  std::string kind;       // CSV "# wmfc <kind> …"
  std::string json_kind;  // JSON "kind"
  Quantiles quantiles = Quantiles::kNone;
  // The rule the thresholds follow: a line under each Markdown title, a sentence ending each
  // LaTeX caption, CSV columns `rule` and `test`, JSON `rule`, `test` and `rule_text`.
  std::optional<ThresholdRule> rule;
  // JSON members after "format_version" and "kind", before the rule's, in this order.
  nlohmann::ordered_json json_fields = nlohmann::ordered_json::object();
  std::string latex_comment;  // "% wmfc <latex_comment>" over each float
  // Sections as subtables of one float with this caption and label, in place of a float each.
  bool latex_subtables = false;
  std::string latex_caption;
  std::string latex_label;
  std::vector<TableColumn> columns;  // after the first column, "Metric"
  std::vector<TableSection> sections;
};

// Every writer walks the sections in order; table_text picks one by format.
std::string markdown_text(const TableModel& table);
std::string latex_text(const TableModel& table);
std::string csv_text(const TableModel& table);
std::string json_text(const TableModel& table);
// An HTML fragment (report.html): per section an <h3>, its notes and a <table class="wmfc-table"
// data-table="<kind>" data-quantile="<q>"> whose rows carry data-metric and whose cells
// data-key (the column's JSON member), the text as Markdown shows it, the best in <strong>.
std::string html_text(const TableModel& table);
// & < > " as entities.
std::string html_escape(const std::string& text);
std::string table_text(const TableModel& table, TableFormat format);

}  // namespace wmfc

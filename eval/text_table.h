// Text tables of the report writers (eval/report.h, eval/summary.h): a header and rows of cells,
// rendered as a Markdown pipe table or a booktabs LaTeX tabular, and the number formats and
// marks that both writers share.
#pragma once

#include <string>
#include <vector>

namespace wmfc {

enum class TableFormat { kMarkdown, kLatex, kCsv, kJson };

namespace text {

struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // each of header.size() cells
};

// Columns padded to their widest cell (in code points); the first column left-aligned, the
// others right-aligned.
std::string markdown(const TextTable& table);
// \begin{tabular}{@{}lc…c@{}} with \toprule, \midrule, \bottomrule.
std::string latex_tabular(const TextTable& table);

std::string format(const char* printf_pattern, double value);  // std::snprintf, one double
std::string quantile_text(double q);                           // 0.9 → "0.90"
std::string percent_label(double q);                           // 0.9 → "90", 0.975 → "97.5"
std::string dash(TableFormat f);                               // an empty cell: "–" or "--"
std::string bold(const std::string& cell, TableFormat f);      // **x** or \textbf{x}
std::string latex_escape(const std::string& text);             // % & _ # $

}  // namespace text
}  // namespace wmfc

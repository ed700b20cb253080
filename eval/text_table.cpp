#include "eval/text_table.h"

#include <algorithm>
#include <cstdio>

namespace wmfc::text {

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

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), pattern, value);
  return buffer;
}

std::string percent_label(double q) {
  return format("%.4g", 100.0 * q);
}

std::string quantile_text(double q) {
  return format("%.2f", q);
}

std::string dash(TableFormat f) {
  return f == TableFormat::kLatex ? "--" : "–";
}

std::string bold(const std::string& cell, TableFormat f) {
  return f == TableFormat::kLatex ? "\\textbf{" + cell + "}" : "**" + cell + "**";
}

std::string latex_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '%' || c == '&' || c == '_' || c == '#' || c == '$') out += '\\';
    out += c;
  }
  return out;
}

}  // namespace wmfc::text

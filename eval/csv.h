// Minimal RFC 4180 CSV for wmfc's result files: fields with a comma, quote or newline are quoted,
// numbers use the shortest text that reads back to the same double. Every file starts with a
// comment line "# wmfc <kind> format_version <N>" (readers skip it and check the version).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace wmfc {

std::string csv_header_comment(const std::string& kind, int format_version);
std::string csv_field(std::string_view text);
// Fields joined by commas, ending in "\n".
std::string csv_row(const std::vector<std::string>& fields);
// Shortest round-trip text; NaN → "" (empty), ±inf → "inf" / "-inf".
std::string csv_number(double value);
std::string csv_integer(std::int64_t value);

struct CsvDocument {
  std::filesystem::path file;
  int format_version = 1;  // 1 when the comment line is absent
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // each of header.size() fields
  std::vector<int> lines;                      // 1-based line of each row, for errors

  // Index of a column; DataError naming the file when it is missing.
  std::size_t column(const std::string& name) const;
  // Typed fields; DataError "<file>:<line>: column '<name>': ..." when they do not parse.
  double number(std::size_t row, std::size_t column) const;  // "" → NaN, "inf" → +inf
  std::int64_t integer(std::size_t row, std::size_t column) const;
  [[noreturn]] void fail(std::size_t row, std::size_t column, const std::string& message) const;
};

// Reads a CSV written by wmfc (or by hand in the same format). DataError naming the file and
// line for unterminated quotes, ragged rows, a missing header or a format version newer than
// `supported_version`.
CsvDocument read_csv(const std::filesystem::path& file, const std::string& kind,
                     int supported_version);

}  // namespace wmfc

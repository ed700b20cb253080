#include "eval/csv.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/artifacts.h"
#include "core/errors.h"

namespace wmfc {

std::string csv_header_comment(const std::string& kind, int format_version) {
  return "# wmfc " + kind + " format_version " + std::to_string(format_version) + "\n";
}

std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string csv_row(const std::vector<std::string>& fields) {
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) out += ',';
    out += csv_field(fields[i]);
  }
  return out + "\n";
}

std::string csv_number(double value) {
  if (std::isnan(value)) return "";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string csv_integer(std::int64_t value) {
  return std::to_string(value);
}

std::size_t CsvDocument::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  throw DataError(file.string() + ": missing column '" + name + "'");
}

void CsvDocument::fail(std::size_t row, std::size_t col, const std::string& message) const {
  throw DataError(file.string() + ":" + std::to_string(lines.at(row)) + ": column '" +
                  header.at(col) + "': " + message);
}

double CsvDocument::number(std::size_t row, std::size_t col) const {
  const std::string& text = rows.at(row).at(col);
  if (text.empty()) return std::numeric_limits<double>::quiet_NaN();
  if (text == "inf" || text == "+inf") return std::numeric_limits<double>::infinity();
  if (text == "-inf") return -std::numeric_limits<double>::infinity();
  double value = 0.0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  if (result.ec != std::errc() || result.ptr != text.data() + text.size()) {
    fail(row, col, "expected a number, got '" + text + "'");
  }
  return value;
}

std::int64_t CsvDocument::integer(std::size_t row, std::size_t col) const {
  const std::string& text = rows.at(row).at(col);
  std::int64_t value = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size()) {
    fail(row, col, "expected an integer, got '" + text + "'");
  }
  return value;
}

CsvDocument read_csv(const std::filesystem::path& file, const std::string& kind,
                     int supported_version) {
  const std::string text = read_text(file);
  CsvDocument doc;
  doc.file = file;
  std::size_t pos = 0;
  int line = 1;
  // Leading comment lines; the first may carry the format version.
  while (pos < text.size() && text[pos] == '#') {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    std::istringstream comment(text.substr(pos, end - pos));
    std::string hash, wmfc, found_kind, key;
    int version = 0;
    if (comment >> hash >> wmfc >> found_kind >> key >> version && wmfc == "wmfc" &&
        key == "format_version") {
      if (found_kind != kind) {
        throw DataError(file.string() + ": is a wmfc " + found_kind + " file, expected " + kind);
      }
      check_format_version(file, kind, version, supported_version);
      doc.format_version = version;
    }
    pos = end + 1;
    ++line;
  }
  std::vector<std::string> record;
  std::string field;
  bool quoted = false, any = false;
  int record_line = line;
  auto end_record = [&] {
    record.push_back(field);
    field.clear();
    const bool blank = record.size() == 1 && record[0].empty() && !any;
    if (!blank) {
      if (doc.header.empty()) {
        doc.header = record;
      } else {
        if (record.size() != doc.header.size()) {
          throw DataError(file.string() + ":" + std::to_string(record_line) + ": expected " +
                          std::to_string(doc.header.size()) + " fields, got " +
                          std::to_string(record.size()));
        }
        doc.rows.push_back(record);
        doc.lines.push_back(record_line);
      }
    }
    record.clear();
    any = false;
  };
  for (; pos < text.size(); ++pos) {
    const char c = text[pos];
    if (quoted) {
      if (c == '"' && pos + 1 < text.size() && text[pos + 1] == '"') {
        field += '"';
        ++pos;
      } else if (c == '"') {
        quoted = false;
      } else {
        if (c == '\n') ++line;
        field += c;
      }
    } else if (c == '"') {
      quoted = any = true;
    } else if (c == ',') {
      record.push_back(field);
      field.clear();
      any = true;
    } else if (c == '\n') {
      end_record();
      record_line = ++line;
    } else if (c != '\r') {
      field += c;
      any = true;
    }
  }
  if (quoted)
    throw DataError(file.string() + ":" + std::to_string(record_line) + ": unterminated quote");
  if (any || !field.empty()) end_record();
  if (doc.header.empty()) throw DataError(file.string() + ": no header line");
  return doc;
}

}  // namespace wmfc

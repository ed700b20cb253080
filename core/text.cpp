#include "core/text.h"

#include <sstream>

namespace wmfc {

std::optional<double> parse_number(const std::string& text) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used == 0 || used != text.size()) return std::nullopt;
  return v;
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string field; std::getline(in, field, separator);)
    out.push_back(field);
  if (text.empty() || text.back() == separator) out.emplace_back();
  return out;
}

}  // namespace wmfc

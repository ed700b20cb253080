#include "core/text.h"

#include <sstream>

#include "core/errors.h"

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

std::pair<std::int64_t, std::int64_t> parse_resolution(const std::string& text,
                                                       const std::string& option) {
  const auto x = text.find('x');
  try {
    std::size_t used_w = 0, used_h = 0;
    if (x != std::string::npos) {
      const std::int64_t w = std::stoll(text.substr(0, x), &used_w);
      const std::int64_t h = std::stoll(text.substr(x + 1), &used_h);
      if (used_w == x && used_h == text.size() - x - 1 && w > 0 && h > 0) return {w, h};
    }
  } catch (const std::exception&) {
  }
  throw UsageError(option + ": expected WIDTHxHEIGHT, got '" + text + "'");
}

}  // namespace wmfc

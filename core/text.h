// Small text helpers for the hand-written formats (CSV rows, option values).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace wmfc {

// The whole of `text` as a number (std::stod syntax, so "nan" and "inf" too); nullopt when it
// is empty, has anything left over, or is not a number.
std::optional<double> parse_number(const std::string& text);

// `text` split at every `separator` (an empty text gives one empty field).
std::vector<std::string> split(const std::string& text, char separator);

// "256x144" → {256, 144}; UsageError naming `option` (a command-line option or config key)
// otherwise.
std::pair<std::int64_t, std::int64_t> parse_resolution(const std::string& text,
                                                       const std::string& option);

}  // namespace wmfc

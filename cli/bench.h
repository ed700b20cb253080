// Helpers shared by the `wmfc bench <what>` commands (cmd_bench*.cpp).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

namespace wmfc::cli {

struct Timing {
  double best_ms = 0;
  double median_ms = 0;
  double cpu_ms = 0;  // median process CPU time (all threads): the work, on a shared machine
};

// One untimed warm-up call, then `repeats` timed ones.
Timing time_calls(int repeats, const std::function<void()>& call);

// "256x144" → {256, 144}; UsageError naming `option` otherwise.
std::pair<std::int64_t, std::int64_t> parse_resolution(const std::string& text,
                                                       const std::string& option);

}  // namespace wmfc::cli

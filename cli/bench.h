// Helpers shared by the `wmfc bench <what>` commands (cmd_bench*.cpp).
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/text.h"

namespace wmfc::cli {

struct Timing {
  double best_ms = 0;
  double median_ms = 0;
  double cpu_ms = 0;  // median process CPU time (all threads): the work, on a shared machine
};

// One untimed warm-up call, then `repeats` timed ones.
Timing time_calls(int repeats, const std::function<void()>& call);

// The options of the benchmarks on synthetic frames (`bench losses`, `bench train`).
struct FrameBenchArgs {
  std::string config_path;             // empty: built-in defaults
  std::vector<std::string> overrides;  // key.path=value, only with a config
  std::string resolution = "256x144";
  int batch = 32;
  int repeats = 5;
};

// Adds -c,--config (an existing file, described by `config_help`), --set, --resolution, --batch
// and --repeats (positive, described by `batch_help` and `repeats_help`) to `command`.
void add_frame_bench_options(CLI::App* command, FrameBenchArgs& args,
                             const std::string& config_help, const std::string& batch_help,
                             const std::string& repeats_help);

}  // namespace wmfc::cli

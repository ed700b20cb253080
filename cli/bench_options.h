// Options shared by the `wmfc bench <what>` commands (cmd_bench*.cpp); the measurements are in
// bench/.
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "bench/measure.h"

namespace wmfc::cli {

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

// UsageError "--set needs --config" when there are `overrides` but no `config_path`.
void check_overrides_have_config(const std::string& config_path,
                                 const std::vector<std::string>& overrides);

// "256x144" → the frame size; UsageError naming `option` otherwise.
bench::FrameSize frame_size(const std::string& text, const std::string& option);

}  // namespace wmfc::cli

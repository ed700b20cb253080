// Command-line options several subcommands share, parsed into the plain values the library
// (pipeline/) takes.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "core/config.h"

#include "pipeline/experiment.h"
#include "pipeline/inspection.h"
#include "pipeline/live.h"

namespace wmfc::cli {

// Adds the `-c,--config` and `--set` options every experiment command takes.
void add_experiment_options(CLI::App* command, std::string& config,
                            std::vector<std::string>& overrides);

// The commands that need a few sections of an experiment config (encode, the benchmarks): loads
// `file` with `overrides`, lets `read` take the typed options of `sections` from the root, and
// then refuses unknown keys inside those sections only (the others belong to other commands).
void read_config_sections(const std::string& file, const std::vector<std::string>& overrides,
                          const std::vector<std::string>& sections,
                          const std::function<void(const Section& root)>& read);

// The `--resume [auto]` and `--overwrite` options of the training commands.
struct RunFolderFlags {
  std::string resume;  // "" (bare --resume), "last" or "auto"
  bool overwrite = false;
  CLI::Option* resume_option = nullptr;
  ResumeMode mode() const;
};
void add_run_folder_options(CLI::App* command, RunFolderFlags& flags);

// The --workers option of calibrate and eval.
void add_workers_option(CLI::App* command, int& workers);

// --bands, --detector, --quantile: which detector `monitor` and `serve` load.
struct DetectorArgs {
  std::string bands;
  DetectorOptions options;
};
void add_detector_options(CLI::App* command, DetectorArgs& args);

// --until-decision and --trim: when `monitor` and `ros` end an inspection before its stream does.
void add_inspection_end_options(CLI::App* command, MonitorOptions& options);

}  // namespace wmfc::cli

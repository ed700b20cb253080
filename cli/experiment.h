// An experiment configuration (experiments/*.yaml): every section read into its typed options
// at once, so a typo anywhere is an error before any work starts, and the resolved document
// (defaults included) can be written into the run folder.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/config.h"
#include "losses/composite.h"
#include "models/data_options.h"
#include "models/tokenizer_factory.h"
#include "models/world_model.h"
#include "training/train_options.h"

namespace wmfc::cli {

struct Experiment {
  Config config;
  std::filesystem::path file;
  std::uint64_t seed = 0;
  DataOptions data;
  CacheOptions cache;
  TokenizerOptions tokenizer;
  WorldModelOptions world_model;
  LossOptions loss;
  TrainRunOptions train;
};

// Loads `file`, applies `overrides` (key.path=value), reads every section and rejects unknown keys.
Experiment load_experiment(const std::filesystem::path& file,
                           const std::vector<std::string>& overrides);

// Adds the `-c,--config` and `--set` options every experiment command takes.
void add_experiment_options(CLI::App* command, std::string& config,
                            std::vector<std::string>& overrides);

// Prepares a run folder (DESIGN §6). A folder that already holds a run is refused unless
// `resume` (its config.resolved.yaml must match the new one, train.epochs aside) or `overwrite`
// (its checkpoints and logs are removed). Writes config.resolved.yaml and opens train.log.
void prepare_run_folder(const std::filesystem::path& out, const std::string& resolved_yaml,
                        bool resume, bool overwrite);

}  // namespace wmfc::cli

// An experiment configuration (experiments/*.yaml): every section read into its typed options
// at once, so a typo anywhere is an error before any work starts, and the resolved document
// (defaults included) can be written into the run folder.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "calibration/options.h"
#include "core/config.h"
#include "eval/options.h"
#include "losses/composite.h"
#include "models/data_options.h"
#include "models/tokenizer_factory.h"
#include "models/world_model.h"
#include "training/task.h"
#include "training/train_options.h"

namespace wmfc {

// `calibration:` beyond the scoring options: which runs to calibrate and where the bands go.
//   calibration:
//     success_run: ../runs/paper/success   # run folders of `wmfc train` (best.pt is used)
//     failure_run: ../runs/paper/failure
//     bands: ../runs/paper/bands.json      # written by calibrate, read by eval/monitor/serve
struct CalibrationRun {
  CalibrationOptions options;
  std::filesystem::path success_run;
  std::filesystem::path failure_run;
  std::filesystem::path bands;
};

// `eval:` beyond the table options: `out`, the folder the results go to.
struct EvalRun {
  EvalOptions options;
  std::filesystem::path out;
};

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
  CalibrationRun calibration;  // defaults unless the config has a `calibration` section
  EvalRun eval;                // defaults unless the config has an `eval` section
};

// Loads `file`, applies `overrides` (key.path=value), reads every section and rejects unknown keys.
Experiment load_experiment(const std::filesystem::path& file,
                           const std::vector<std::string>& overrides);

// Reads an already parsed configuration (e.g. the one recorded in bands.json).
Experiment experiment_from(Config config, const std::filesystem::path& file);

// Rewrites every path of `e` as an absolute path, in the options and in e.config, so that the
// commands' logs and messages name files independently of the working directory. (bands.json
// records its experiment with Config::resolved_yaml_relative_to, relative to its own folder.)
void make_paths_absolute(Experiment& e);

// How a training command treats a run folder that may hold an earlier run.
//   kFresh  the folder must not hold a run (unless --overwrite)
//   kLast   `--resume`: continue from last.pt, which must exist
//   kAuto   `--resume auto`: continue from last.pt when it exists, else start fresh (one command
//           line for a preemptible job's first start and every restart, like Lightning's
//           ckpt_path="last"); the log says which it did
enum class ResumeMode { kFresh, kLast, kAuto };

// Prepares a run folder (DESIGN §6) and returns whether training continues from last.pt. A
// folder that already holds a run is refused unless resumed (its config.resolved.yaml must match
// the new one, train.epochs aside) or `overwrite` (its checkpoints and logs are removed). kAuto
// without last.pt starts fresh, removing what a run killed before its first checkpoint left, but
// refuses a folder whose config.resolved.yaml differs. Writes config.resolved.yaml and opens
// train.log.
bool prepare_run_folder(const std::filesystem::path& out, const std::string& resolved_yaml,
                        ResumeMode resume, bool overwrite);

struct FitResult {
  std::int64_t epochs = 0;  // epochs completed, resumed ones included
  std::filesystem::path best_path;
  double best_score = 0.0;  // the minimum val_loss
};

// Trains `task` in the run folder e.train.out: prepares it (prepare_run_folder, with the resolved
// config of `e`), attaches the callbacks of every wmfc run (EarlyStopping on val_loss with
// train.patience and train.min_delta, MetricsLogger, ProgressBar, ModelCheckpoint), lets
// SIGINT/SIGTERM stop it after the current step, and with `resume` continues from last.pt.
// `architecture` is the signature stored in and checked against the checkpoints.
FitResult fit_in_run_folder(TrainingTask& task, const Experiment& e,
                            const std::string& architecture, ResumeMode resume, bool overwrite);

}  // namespace wmfc

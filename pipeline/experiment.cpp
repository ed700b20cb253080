#include "pipeline/experiment.h"

#include <spdlog/spdlog.h>

#include "core/artifacts.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/interrupt.h"
#include "core/logging.h"
#include "training/callbacks.h"
#include "training/trainer.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// A YAML double-quoted scalar holding `text`.
std::string yaml_quoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

void read_calibration(const Section& s, bool class_head, CalibrationRun& run) {
  run.options = calibration_options_from(s, class_head);
  run.success_run = s.path("success_run", "../runs/paper/success");
  run.failure_run = s.path("failure_run", "../runs/paper/failure");
  run.bands = s.path("bands", "../runs/paper/bands.json");
}

}  // namespace

Experiment load_experiment(const fs::path& file, const std::vector<std::string>& overrides) {
  return experiment_from(Config::load(file, overrides), file);
}

Experiment experiment_from(Config config, const fs::path& file) {
  Experiment e;
  e.config = std::move(config);
  e.file = file;
  const Section root = e.config.root();
  e.seed = static_cast<std::uint64_t>(root.int_in_range("seed", 0, 0, 1LL << 53));
  e.data = data_options_from(root.child("data"));
  e.cache = cache_options_from(root.child("cache"));
  e.tokenizer = tokenizer_options_from(root.child("tokenizer"));
  e.world_model =
      world_model_options_from(root.child("world_model"), tokenizer_latent_channels(e.tokenizer));
  e.loss = loss_options_from(root.child("loss"));
  e.train = train_options_from(root.child("train"), e.seed, "runs/world_model");
  if (root.has("calibration"))
    read_calibration(root.child("calibration"), e.world_model.class_head(), e.calibration);
  e.calibration.options.statistics.seed = e.seed;
  if (root.has("eval")) {
    const Section s = root.child("eval");
    e.eval.options = eval_options_from(s);
    e.eval.out = s.path("out", "../runs/paper/eval");
  }
  root.reject_unknown();
  return e;
}

void make_paths_absolute(Experiment& e) {
  const auto fix = [&](fs::path& path, const std::string& key) {
    if (path.empty()) return;
    path = fs::absolute(path).lexically_normal();
    e.config.set(key + "=" + yaml_quoted(path.string()));
  };
  fix(e.data.manifest, "data.manifest");
  fix(e.cache.dir, "cache.dir");
  fix(e.tokenizer.checkpoint, "tokenizer.checkpoint");
  fix(e.tokenizer.cosmos_weights, "tokenizer.cosmos.weights");
  if (!e.loss.perceptual().lpips_weights().empty()) {
    fs::path weights = e.loss.perceptual().lpips_weights();
    fix(weights, "loss.perceptual.lpips_weights");
    e.loss.perceptual().lpips_weights(weights);
  }
  fix(e.calibration.success_run, "calibration.success_run");
  fix(e.calibration.failure_run, "calibration.failure_run");
  fix(e.calibration.bands, "calibration.bands");
  fix(e.eval.out, "eval.out");
}

namespace {

// The keys of a run's recorded config that differ from `resolved_yaml`, train.epochs aside; a
// ConfigError listing them when there are any.
void check_same_run(const fs::path& resolved, const std::string& resolved_yaml,
                    const std::string& why) {
  if (!fs::exists(resolved)) return;
  const auto diff = Config::differences(read_text(resolved), resolved_yaml, {"train.epochs"});
  if (diff.empty()) return;
  std::string list;
  for (const auto& d : diff)
    list += "\n  " + d;
  throw ConfigError(resolved.string() + ": " + why + " needs the config of the run (only " +
                    "train.epochs may change); these keys differ:" + list);
}

void remove_run_files(const fs::path& out) {
  for (const char* name : {"last.pt", "best.pt", "metrics.csv", "metrics.jsonl", "train.log",
                           "predictors.json", "predictors_train.json", "predictors_calib.json"}) {
    fs::remove(out / name);
  }
}

}  // namespace

bool prepare_run_folder(const fs::path& out, const std::string& resolved_yaml, ResumeMode resume,
                        bool overwrite) {
  const fs::path last = out / "last.pt";
  const fs::path resolved = out / "config.resolved.yaml";
  if (resume != ResumeMode::kFresh && overwrite) {
    throw UsageError("--resume and --overwrite exclude each other");
  }
  bool resuming = false;
  if (resume == ResumeMode::kLast) {
    if (!fs::exists(last)) {
      throw UsageError(out.string() + ": nothing to resume (no last.pt); run without --resume " +
                       "or with --resume auto");
    }
    check_same_run(resolved, resolved_yaml, "--resume");
    resuming = true;
  } else if (resume == ResumeMode::kAuto) {
    check_same_run(resolved, resolved_yaml, "--resume auto");
    resuming = fs::exists(last);
    if (!resuming) remove_run_files(out);  // what a run killed before its first last.pt left
  } else if (fs::exists(last) || fs::exists(out / "best.pt")) {
    if (!overwrite) {
      throw UsageError(out.string() + " already holds a run; pass --resume to continue it or " +
                       "--overwrite to replace it");
    }
    remove_run_files(out);
  }
  atomic_write_text(resolved, resolved_yaml);
  add_log_file(out / "train.log");
  if (resume == ResumeMode::kAuto) {
    if (resuming) {
      spdlog::info("--resume auto: {} exists, continuing that run", last.string());
    } else {
      spdlog::info("--resume auto: nothing to resume in {} (no last.pt), starting fresh",
                   out.string());
    }
  }
  return resuming;
}

FitResult fit_in_run_folder(TrainingTask& task, const Experiment& e,
                            const std::string& architecture, ResumeMode resume, bool overwrite) {
  const TrainRunOptions& run = e.train;
  TrainerOptions options = run.trainer;
  options.resolved_config(e.config.resolved_yaml());
  options.architecture(architecture);
  // Data parallel: rank 0 prepares the folder; every rank then resumes as it decided, from the
  // same last.pt, which they must all see (a shared filesystem on several machines).
  const auto group = default_group();
  bool resuming = false;
  if (group) {
    resuming = group->main_first([&] {
      return prepare_run_folder(run.out, options.resolved_config(), resume, overwrite) ? "resume"
                                                                                       : "fresh";
    }) == "resume";
    if (resuming && !fs::exists(run.out / "last.pt")) {
      throw DataError((run.out / "last.pt").string() + ": rank " + std::to_string(group->rank()) +
                      " does not see the checkpoint rank 0 resumes from; the run folder must be "
                      "on a filesystem every rank sees");
    }
  } else {
    resuming = prepare_run_folder(run.out, options.resolved_config(), resume, overwrite);
  }

  Trainer trainer(options);
  trainer.distribute(group);
  trainer.add_callback(std::make_shared<EarlyStopping>("val_loss", run.patience, run.min_delta,
                                                       "min", run.monitored_from()));
  trainer.add_callback(std::make_shared<MetricsLogger>(run.out));
  trainer.add_callback(std::make_shared<ProgressBar>());
  auto checkpoint = std::make_shared<ModelCheckpoint>(run.out);
  trainer.add_callback(checkpoint);
  install_stop_signals();
  trainer.fit(task, resuming ? run.out / "last.pt" : fs::path());
  return {trainer.epoch(), checkpoint->best_model_path(), checkpoint->best_model_score()};
}

}  // namespace wmfc

#include "cli/experiment.h"

#include <CLI/CLI.hpp>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/logging.h"

namespace wmfc::cli {
namespace fs = std::filesystem;

Experiment load_experiment(const fs::path& file, const std::vector<std::string>& overrides) {
  Experiment e;
  e.config = Config::load(file);
  e.file = file;
  for (const auto& assignment : overrides)
    e.config.set(assignment);
  const Section root = e.config.root();
  e.seed = static_cast<std::uint64_t>(root.int_in_range("seed", 0, 0, 1LL << 53));
  e.data = data_options_from(root.child("data"));
  e.cache = cache_options_from(root.child("cache"));
  e.tokenizer = tokenizer_options_from(root.child("tokenizer"));
  e.world_model =
      world_model_options_from(root.child("world_model"), e.tokenizer.native.latent_channels());
  e.loss = loss_options_from(root.child("loss"));
  e.train = train_options_from(root.child("train"), e.seed, "runs/world_model");
  root.reject_unknown();
  return e;
}

void add_experiment_options(CLI::App* command, std::string& config,
                            std::vector<std::string>& overrides) {
  command->add_option("-c,--config", config, "experiment config (experiments/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--set", overrides, "override a config key: key.path=value (repeatable)");
}

void prepare_run_folder(const fs::path& out, const std::string& resolved_yaml, bool resume,
                        bool overwrite) {
  const fs::path last = out / "last.pt";
  const fs::path resolved = out / "config.resolved.yaml";
  if (resume && overwrite) throw UsageError("--resume and --overwrite exclude each other");
  if (resume) {
    if (!fs::exists(last)) {
      throw UsageError(out.string() + ": nothing to resume (no last.pt); run without --resume");
    }
    if (fs::exists(resolved)) {
      const auto diff = Config::differences(read_text(resolved), resolved_yaml, {"train.epochs"});
      if (!diff.empty()) {
        std::string list;
        for (const auto& d : diff)
          list += "\n  " + d;
        throw ConfigError(resolved.string() + ": --resume needs the config of the run (only " +
                          "train.epochs may change); these keys differ:" + list);
      }
    }
  } else if (fs::exists(last) || fs::exists(out / "best.pt")) {
    if (!overwrite) {
      throw UsageError(out.string() + " already holds a run; pass --resume to continue it or " +
                       "--overwrite to replace it");
    }
    for (const char* name : {"last.pt", "best.pt", "metrics.csv", "metrics.jsonl", "train.log"}) {
      fs::remove(out / name);
    }
  }
  atomic_write_text(resolved, resolved_yaml);
  add_log_file(out / "train.log");
}

}  // namespace wmfc::cli

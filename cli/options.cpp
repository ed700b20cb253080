#include "cli/options.h"

namespace wmfc::cli {

void read_config_sections(const std::string& file, const std::vector<std::string>& overrides,
                          const std::vector<std::string>& sections,
                          const std::function<void(const Section& root)>& read) {
  const Config config = Config::load(file, overrides);
  const Section root = config.root();
  read(root);
  for (const auto& section : sections)
    root.child(section).reject_unknown();
}

void add_experiment_options(CLI::App* command, std::string& config,
                            std::vector<std::string>& overrides) {
  command->add_option("-c,--config", config, "experiment config (experiments/*.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--set", overrides, "override a config key: key.path=value (repeatable)");
}

ResumeMode RunFolderFlags::mode() const {
  if (resume_option == nullptr || resume_option->count() == 0) return ResumeMode::kFresh;
  return resume == "auto" ? ResumeMode::kAuto : ResumeMode::kLast;
}

void add_run_folder_options(CLI::App* command, RunFolderFlags& flags) {
  flags.resume_option =
      command
          ->add_option("--resume", flags.resume,
                       "continue the run in train.out from its last.pt; `--resume auto` starts "
                       "fresh when there is no last.pt yet (one command line for every restart)")
          ->expected(0, 1)
          ->check(CLI::IsMember({"last", "auto"}));
  command->add_flag("--overwrite", flags.overwrite, "replace a previous run in train.out");
}

void add_workers_option(CLI::App* command, int& workers) {
  command->add_option("--workers", workers, "videos scored at once (0 = one per --threads thread)")
      ->check(CLI::NonNegativeNumber);
}

void add_detector_options(CLI::App* command, DetectorArgs& args) {
  command->add_option("--bands", args.bands, "bands.json written by `wmfc calibrate`")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--detector,--metric", args.options.detector,
                      "the score whose bands decide, or a combination of scores such as "
                      "\"bonferroni(reader+latent_pred_error)\" (default: the detector the "
                      "bands' experiment names, its eval.detector)");
  command
      ->add_option("--quantile", args.options.quantile,
                   "level q = 1 - alpha of the thresholds (rule and test: the bands')")
      ->check(CLI::Range(0.0, 1.0));
}

void add_inspection_end_options(CLI::App* command, MonitorOptions& options) {
  command->add_flag("--until-decision", options.until_decision,
                    "stop at the first frame pair that decides (a detector fired)");
  command
      ->add_option("--trim", options.trim_frames,
                   "classify at most this many kept frames (0 = all; -1 = data.trim_frames of "
                   "the calibrated experiment, as `wmfc eval` reads videos)")
      ->check(CLI::Range(std::int64_t{-1}, std::int64_t{1} << 40));
}

}  // namespace wmfc::cli

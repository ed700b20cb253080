// `wmfc config show -c FILE [--set key=value …] [--key KEY]`: the configuration an experiment
// command would run with — `base:` files merged, overrides applied, every default filled in, every
// path resolved against the file that set it and given relative to the working directory when it
// lies inside it (absolute elsewhere) — as YAML, or the value of one key. Scripts and studies read
// configs this way instead of parsing YAML themselves.
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "cli/options.h"
#include "pipeline/experiment.h"

namespace wmfc::cli {

void add_config_command(CLI::App& app, Registry& registry) {
  CLI::App* config = registry.add(app, "config", "experiment configuration tools", nullptr);
  config->require_subcommand(1);
  static std::string config_path;
  static std::vector<std::string> overrides;
  static std::string key;
  CLI::App* show = registry.add(
      *config, "show",
      "print the resolved configuration (base: merged, --set applied, defaults filled in, paths "
      "resolved), or one key of it",
      [] {
        const Experiment e = load_experiment(config_path, overrides);
        const std::filesystem::path here = std::filesystem::current_path();
        if (key.empty()) {
          std::printf("%s", e.config.resolved_yaml_relative_to(here).c_str());
        } else {
          std::printf("%s\n", e.config.resolved_value_relative_to(key, here).c_str());
        }
      });
  add_experiment_options(show, config_path, overrides);
  show->add_option("--key", key,
                   "print only this key's value (e.g. data.resolution: a scalar as text, a list or "
                   "map in YAML flow style)");
}

}  // namespace wmfc::cli

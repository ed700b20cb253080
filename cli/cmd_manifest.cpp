// `wmfc manifest check PATH`: validates a data-set manifest (its regime included) and prints
// per-split/per-class counts and videos per station and split.
#include <cstdio>

#include "cli/commands.h"
#include "core/manifest.h"

namespace wmfc::cli {

void add_manifest_command(CLI::App& app, Registry& registry) {
  CLI::App* manifest = registry.add(app, "manifest", "data-set manifest tools", nullptr);
  manifest->require_subcommand(1);
  static std::string path;
  static bool no_probe = false;
  CLI::App* check =
      registry.add(*manifest, "check", "validate a manifest and print its counts", [] {
        const Manifest m = load_manifest(path, !no_probe);
        const std::string regime =
            m.regime == Regime::kUndeclared
                ? std::string("no regime declared")
                : std::string("regime ") + to_string(m.regime) + " (its splits agree)";
        std::printf("%s: %zu videos, valid, %s\n%s%s", path.c_str(), m.videos.size(),
                    regime.c_str(), m.counts_table().c_str(), m.stations_table().c_str());
      });
  check->add_option("path", path, "manifest.yaml")->required();
  check->add_flag("--no-probe", no_probe, "skip opening every video (onset_s vs duration)");
}

}  // namespace wmfc::cli

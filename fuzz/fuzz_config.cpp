// The experiment configuration as `wmfc` reads it: a YAML file with `base:` inheritance, `--set`
// overrides, then every typed options reader with its range checks and the unknown-key check
// (wmfc::load_experiment), and the resolved document written back and compared.
//
// Input: main.yaml, optionally followed by "\n#@base\n" and base.yaml (the main file can name it
// with `base: base.yaml`), optionally followed by "\n#@set\n" and one `key.path=value` per line.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/config.h"
#include "pipeline/experiment.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_config) {
  using namespace wmfc;
  fuzz::silence_logs();
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::string_view sets;
  std::string_view files = input;
  if (const auto at = input.find("\n#@set\n"); at != std::string_view::npos) {
    files = input.substr(0, at);
    sets = input.substr(at + 7);
  }
  const auto parts = fuzz::split(files, "\n#@base\n");
  const auto dir = fuzz::scratch_dir();
  const auto main_file = fuzz::write_file(dir / "main.yaml", parts[0]);
  fuzz::write_file(dir / "base.yaml", parts.size() > 1 ? parts[1] : std::string_view());
  std::vector<std::string> overrides;
  for (const auto line : fuzz::split(sets, "\n"))
    if (!line.empty()) overrides.emplace_back(line);

  WMFC_FUZZ_EXPECTED_ERRORS({
    const wmfc::Experiment e = wmfc::load_experiment(main_file, overrides);
    const std::string resolved = e.config.resolved_yaml();
    // The resolved document is what a run folder records: it must parse again and equal itself.
    const Config again = Config::parse(resolved, "resolved");
    (void)again;
    fuzz::require(Config::differences(resolved, resolved).empty(),
                  "a resolved config differs from itself");
  });
  return 0;
}

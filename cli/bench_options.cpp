#include "cli/bench_options.h"

#include "core/errors.h"
#include "core/text.h"

namespace wmfc::cli {

void add_frame_bench_options(CLI::App* command, FrameBenchArgs& args,
                             const std::string& config_help, const std::string& batch_help,
                             const std::string& repeats_help) {
  command->add_option("-c,--config", args.config_path, config_help)->check(CLI::ExistingFile);
  command->add_option("--set", args.overrides,
                      "override a config key: key.path=value (repeatable)");
  command->add_option("--resolution", args.resolution, "frame size WIDTHxHEIGHT");
  command->add_option("--batch", args.batch, batch_help)->check(CLI::PositiveNumber);
  command->add_option("--repeats", args.repeats, repeats_help)->check(CLI::PositiveNumber);
}

void check_overrides_have_config(const std::string& config_path,
                                 const std::vector<std::string>& overrides) {
  if (config_path.empty() && !overrides.empty()) throw UsageError("--set needs --config");
}

bench::FrameSize frame_size(const std::string& text, const std::string& option) {
  const auto [width, height] = parse_resolution(text, option);
  return {width, height};
}

}  // namespace wmfc::cli

#include "cli/bench.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <vector>

#include "core/errors.h"

namespace wmfc::cli {

Timing time_calls(int repeats, const std::function<void()>& call) {
  call();
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const std::clock_t cpu_start = std::clock();
    const auto start = std::chrono::steady_clock::now();
    call();
    wall.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    cpu.push_back(1e3 * static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall.front(), wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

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

}  // namespace wmfc::cli

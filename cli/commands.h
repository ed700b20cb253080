// The `wmfc` subcommands. Each cli/cmd_*.cpp adds its subcommand (options and defaults) to the
// app and registers the action that runs it; `main` runs the action of the subcommand given.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace wmfc::cli {

// Options shared by every subcommand.
struct GlobalOptions {
  std::string log_level = "info";
  bool quiet = false;
  std::string log_file;
  int threads = 0;  // 0 = all cores
};

// What `main` must know of a command before it runs it.
struct CommandTraits {
  bool data_parallel = false;  // may run as one rank of a data-parallel job (`wmfc launch`)
  bool live = false;  // classifies frame by frame: one thread unless --threads says otherwise
};
inline constexpr CommandTraits kDataParallel{true, false};
inline constexpr CommandTraits kLive{false, true};

class Registry {
 public:
  // Adds a subcommand under `parent` whose `action` runs when it is the one given.
  CLI::App* add(CLI::App& parent, const std::string& name, const std::string& description,
                std::function<void()> action, CommandTraits traits = {});
  // The traits of the deepest subcommand that was parsed (defaults when none was).
  CommandTraits selected_traits() const;
  // The data-parallel commands' names ("tokenizer train, train, … and eval"), for messages.
  std::string data_parallel_names() const;
  // Runs the action of the deepest subcommand that was parsed; false when none was.
  bool run_selected() const;

 private:
  struct Command {
    CLI::App* app;
    std::function<void()> action;
    CommandTraits traits;
  };
  const Command* selected() const;
  std::vector<Command> commands_;
};

void add_info_command(CLI::App& app, Registry& registry);
void add_manifest_command(CLI::App& app, Registry& registry);
void add_config_command(CLI::App& app, Registry& registry);
void add_train_command(CLI::App& app, Registry& registry);
void add_predictors_command(CLI::App& app, Registry& registry);
void add_tokenizer_command(CLI::App& app, Registry& registry);
void add_synth_command(CLI::App& app, Registry& registry);
void add_read_command(CLI::App& app, Registry& registry);
void add_encode_command(CLI::App& app, Registry& registry);
void add_calibrate_command(CLI::App& app, Registry& registry);
void add_eval_command(CLI::App& app, Registry& registry);
void add_monitor_command(CLI::App& app, Registry& registry);
void add_ros_command(CLI::App& app, Registry& registry);
void add_serve_command(CLI::App& app, Registry& registry);
void add_launch_command(CLI::App& app, Registry& registry);
void add_bench_command(CLI::App& app, Registry& registry);
void add_bench_losses_command(CLI::App& app, Registry& registry);
void add_bench_train_command(CLI::App& app, Registry& registry);
void add_bench_monitor_command(CLI::App& app, Registry& registry);
void add_bench_score_command(CLI::App& app, Registry& registry);
// The `wmfc bench` parent (created on first use): `bench losses`, `bench train` … attach to it.
CLI::App* bench_command(CLI::App& app, Registry& registry);

}  // namespace wmfc::cli

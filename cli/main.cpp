// wmfc: runtime failure classification with latent world models and conformal prediction.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <thread>

#include "cli/commands.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/logging.h"
#include "core/runtime.h"

#ifndef WMFC_VERSION
#define WMFC_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
  using namespace wmfc;
  CLI::App app{
      "wmfc: runtime failure classification of inspection robots with latent world "
      "models and conformal prediction",
      "wmfc"};
  app.set_version_flag("--version", std::string("wmfc ") + WMFC_VERSION);
  app.option_defaults()->always_capture_default();
  app.require_subcommand(1);
  app.fallthrough();

  cli::GlobalOptions global;
  app.add_option("--log-level", global.log_level, "trace|debug|info|warn|error|off");
  app.add_flag("-q,--quiet", global.quiet, "only warnings and errors, no progress bars");
  app.add_option("--log-file", global.log_file, "also write the log to this file");
  app.add_option("--threads", global.threads,
                 "worker threads (0 = all cores; monitor, serve and bench monitor: one per "
                 "classification)")
      ->check(CLI::NonNegativeNumber);

  cli::Registry registry;
  cli::add_info_command(app, registry);
  cli::add_manifest_command(app, registry);
  cli::add_config_command(app, registry);
  cli::add_tokenizer_command(app, registry);
  cli::add_train_command(app, registry);
  cli::add_predictors_command(app, registry);
  cli::add_synth_command(app, registry);
  cli::add_read_command(app, registry);
  cli::add_encode_command(app, registry);
  cli::add_calibrate_command(app, registry);
  cli::add_eval_command(app, registry);
  cli::add_monitor_command(app, registry);
  cli::add_ros_command(app, registry);
  cli::add_serve_command(app, registry);
  cli::add_launch_command(app, registry);
  cli::add_bench_command(app, registry);
  cli::add_bench_losses_command(app, registry);
  cli::add_bench_train_command(app, registry);
  cli::add_bench_monitor_command(app, registry);
  cli::add_bench_score_command(app, registry);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "wmfc: error: %s\n", e.what());
    std::fprintf(stderr, "run 'wmfc --help' for usage\n");
    return static_cast<int>(ExitCode::kUsage);
  }

  try {
    // A rank of a data-parallel job (WORLD_SIZE > 1, set by `wmfc launch` or torchrun) joins
    // its group first; ranks other than 0 log warnings only, unless --log-level says otherwise.
    const DistributedOptions distributed = distributed_options_from_environment();
    LoggingOptions logging;
    logging.level = global.log_level;
    logging.quiet = global.quiet;
    logging.file = global.log_file;
    const cli::CommandTraits traits = registry.selected_traits();
    if (distributed.world_size > 1) {
      if (!traits.data_parallel) {
        throw UsageError("WORLD_SIZE=" + std::to_string(distributed.world_size) + ": only " +
                         registry.data_parallel_names() +
                         " run data-parallel; run this command in one process");
      }
      logging.prefix = "[rank " + std::to_string(distributed.rank) + "] ";
      if (distributed.rank != 0 && app.count("--log-level") == 0) logging.level = "warn";
    }
    setup_logging(logging);
    // FFmpeg's own messages about a damaged file ("ac-tex damaged at 10 7", "partial file")
    // would come before wmfc's one line naming the file and the problem; they are kept for
    // --log-level debug|trace, and an OPENCV_FFMPEG_LOGLEVEL the user set is left alone.
    if (global.log_level != "debug" && global.log_level != "trace") {
      ::setenv("OPENCV_FFMPEG_LOGLEVEL", "0", 0);  // AV_LOG_PANIC: read before OpenCV opens FFmpeg
    }
    tune_allocator();
    // Live classification works on one frame at a time, which a second intra-op thread barely
    // speeds up and OpenMP's barrier waits slow down (docs/runtime.md): one thread by default,
    // also in `bench monitor`, which measures those two commands as they run.
    int threads = global.threads == 0 && traits.live ? 1 : global.threads;
    if (distributed.world_size > 1 && threads == 0) {
      // The ranks on one machine share its cores.
      const char* local_world = std::getenv("LOCAL_WORLD_SIZE");
      const int ranks_here = local_world ? std::max(1, std::atoi(local_world)) : 1;
      threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / ranks_here);
    }
    set_threads(threads);
    if (distributed.world_size > 1) join_default_group_from_environment();
    if (!registry.run_selected()) throw UsageError("no subcommand given");
    return 0;
  } catch (const Error& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "wmfc: error: %s\n", e.what());
    return static_cast<int>(e.exit_code());
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "wmfc: error: %s\n", e.what());
    return static_cast<int>(ExitCode::kRuntime);
  }
}

// wmfc: runtime failure classification with latent world models and conformal prediction.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <exception>

#include "cli/commands.h"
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
                 "worker threads (0 = all cores; monitor and serve: one per classification)")
      ->check(CLI::NonNegativeNumber);

  cli::Registry registry;
  cli::add_info_command(app, registry);
  cli::add_manifest_command(app, registry);
  cli::add_tokenizer_command(app, registry);
  cli::add_train_command(app, registry);
  cli::add_predictors_command(app, registry);
  cli::add_synth_command(app, registry);
  cli::add_read_command(app, registry);
  cli::add_encode_command(app, registry);
  cli::add_calibrate_command(app, registry);
  cli::add_eval_command(app, registry);
  cli::add_monitor_command(app, registry);
  cli::add_serve_command(app, registry);
  cli::add_bench_command(app, registry);
  cli::add_bench_losses_command(app, registry);
  cli::add_bench_train_command(app, registry);
  cli::add_bench_monitor_command(app, registry);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "wmfc: error: %s\n", e.what());
    std::fprintf(stderr, "run 'wmfc --help' for usage\n");
    return static_cast<int>(ExitCode::kUsage);
  }

  try {
    setup_logging({global.log_level, global.quiet, global.log_file});
    // FFmpeg's own messages about a damaged file ("ac-tex damaged at 10 7", "partial file")
    // would come before wmfc's one line naming the file and the problem; they are kept for
    // --log-level debug|trace, and an OPENCV_FFMPEG_LOGLEVEL the user set is left alone.
    if (global.log_level != "debug" && global.log_level != "trace") {
      ::setenv("OPENCV_FFMPEG_LOGLEVEL", "0", 0);  // AV_LOG_PANIC: read before OpenCV opens FFmpeg
    }
    tune_allocator();
    // Live classification works on one frame at a time, which a second intra-op thread barely
    // speeds up and OpenMP's barrier waits slow down (docs/runtime.md): one thread by default.
    const bool live = app.got_subcommand("monitor") || app.got_subcommand("serve");
    set_threads(global.threads == 0 && live ? 1 : global.threads);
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

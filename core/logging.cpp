#include "core/logging.h"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "core/errors.h"
#include "core/progress.h"

namespace wmfc {

void setup_logging(const LoggingOptions& options) {
  auto level = spdlog::level::from_str(options.level);
  if (level == spdlog::level::off && options.level != "off") {
    throw UsageError("--log-level: unknown level '" + options.level +
                     "' (trace|debug|info|warn|error|off)");
  }
  if (options.quiet && level < spdlog::level::warn) level = spdlog::level::warn;
  auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  console->set_level(level);
  console->set_pattern(options.prefix + "[%H:%M:%S] %^%l%$ %v");
  auto logger = std::make_shared<spdlog::logger>("wmfc", console);
  logger->set_level(spdlog::level::trace);
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
  Progress::set_enabled(!options.quiet);
  if (!options.file.empty()) add_log_file(options.file);
}

void add_log_file(const std::filesystem::path& file) {
  try {
    if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
    auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(file.string(), false);
    sink->set_level(spdlog::level::debug);
    sink->set_pattern("[%Y-%m-%d %H:%M:%S.%e] %l %v");
    spdlog::default_logger()->sinks().push_back(sink);
  } catch (const spdlog::spdlog_ex& e) {
    throw RuntimeError(file.string() + ": cannot open log file: " + e.what());
  }
}

}  // namespace wmfc

// Logging set-up. Libraries log through spdlog's default logger; `main` calls `setup_logging`
// once. Diagnostics go to stderr (and optionally a file); results never go through the logger.
#pragma once

#include <filesystem>
#include <string>

namespace wmfc {

struct LoggingOptions {
  std::string level = "info";  // trace|debug|info|warn|error|off
  bool quiet = false;          // only warnings and errors on stderr, no progress bars
  std::filesystem::path file;  // also log (at debug level) to this file when not empty
  std::string prefix;          // before every stderr line, e.g. "[rank 1] " in a data-parallel job
};

void setup_logging(const LoggingOptions& options);
// Adds a file sink (e.g. a run folder's train.log) to the default logger.
void add_log_file(const std::filesystem::path& file);

}  // namespace wmfc

// Typed errors thrown by every wmfc library. Only `main` turns them into a message and an exit
// code.
#pragma once

#include <stdexcept>
#include <string>

namespace wmfc {

// Exit codes of the `wmfc` binary, one per error family.
enum class ExitCode : int {
  kOk = 0,
  kRuntime = 1,  // RuntimeError and anything unexpected
  kUsage = 2,    // bad command line or configuration
  kData = 3,     // unreadable or invalid input data
  kInterrupted = 130,
};

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
  virtual ExitCode exit_code() const { return ExitCode::kRuntime; }
};

// Bad command line: unknown option, missing argument, conflicting flags.
class UsageError : public Error {
 public:
  using Error::Error;
  ExitCode exit_code() const override { return ExitCode::kUsage; }
};

// Bad configuration: malformed YAML, unknown key, wrong type, value out of range.
class ConfigError : public Error {
 public:
  using Error::Error;
  ExitCode exit_code() const override { return ExitCode::kUsage; }
};

// Bad input data: missing/corrupt video, invalid manifest, empty split, stale artifact.
class DataError : public Error {
 public:
  using Error::Error;
  ExitCode exit_code() const override { return ExitCode::kData; }
};

// Failure while computing: NaN loss, shape mismatch inside a model, I/O failure on write.
class RuntimeError : public Error {
 public:
  using Error::Error;
  ExitCode exit_code() const override { return ExitCode::kRuntime; }
};

// Thrown when SIGINT/SIGTERM asked a long job to stop after it saved its state.
class Interrupted : public Error {
 public:
  using Error::Error;
  ExitCode exit_code() const override { return ExitCode::kInterrupted; }
};

}  // namespace wmfc

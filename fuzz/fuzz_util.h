// Shared plumbing of the libFuzzer targets (docs/reliability.md): a scratch folder per process,
// byte-exact file writes, and the one rule every target checks. A parser of outside bytes may
// throw wmfc's typed errors (DataError, ConfigError, UsageError, ...), which `main` turns into a
// message and an exit code; anything else that escapes it (a std::out_of_range, a YAML or JSON
// library exception, a crash, a sanitizer report) is a finding, and libFuzzer stops on it.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/logging.h"

namespace wmfc::fuzz {

// A folder private to this process, removed at exit.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "wmfc-fuzz-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed: " + tmpl);
    static const std::string removed = tmpl;
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(removed, ignored);
    });
    return std::filesystem::path(tmpl);
  }();
  return dir;
}

inline std::filesystem::path write_file(const std::filesystem::path& file, std::string_view bytes) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return file;
}

// Splits `data` at every occurrence of `separator` (the multi-file inputs of some targets).
inline std::vector<std::string_view> split(std::string_view data, std::string_view separator) {
  std::vector<std::string_view> parts;
  for (;;) {
    const std::size_t at = data.find(separator);
    if (at == std::string_view::npos) break;
    parts.push_back(data.substr(0, at));
    data.remove_prefix(at + separator.size());
  }
  parts.push_back(data);
  return parts;
}

// Logging off (once per process): the targets' work is to throw, not to talk.
inline void silence_logs() {
  static const bool done = [] {
    LoggingOptions options;
    options.level = "off";
    setup_logging(options);
    return true;
  }();
  (void)done;
}

// Stops the run with a message when an invariant of a parsed result does not hold.
inline void require(bool condition, const char* what) {
  if (!condition) {
    std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
    std::abort();
  }
}

}  // namespace wmfc::fuzz

// The entry point of target `name`. In the libFuzzer build (WMFC_FUZZ) it is libFuzzer's
// LLVMFuzzerTestOneInput; in the normal build the same body is registered under `name` in the
// replay driver (fuzz/replay_main.cpp), which runs the seed corpora and the regression inputs
// as a ctest test with gcc and no sanitizer.
#if defined(WMFC_LIBFUZZER)
#define WMFC_FUZZ_TARGET(name) \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
#else
namespace wmfc::fuzz {
using Entry = int (*)(const std::uint8_t*, std::size_t);
std::vector<std::pair<std::string, Entry> >& targets();
struct Registrar {
  Registrar(const char* name, Entry entry) { targets().emplace_back(name, entry); }
};
}  // namespace wmfc::fuzz
#define WMFC_FUZZ_TARGET(name)                                                   \
  static int name##_one_input(const std::uint8_t* data, std::size_t size);       \
  static const wmfc::fuzz::Registrar name##_registrar(#name, &name##_one_input); \
  static int name##_one_input(const std::uint8_t* data, std::size_t size)
#endif

// Runs `body`; wmfc's typed errors are the expected answer to bad bytes.
#define WMFC_FUZZ_EXPECTED_ERRORS(...) \
  try {                                \
    __VA_ARGS__;                       \
  } catch (const wmfc::Error&) {       \
  }

// Small helpers shared by every test folder: a temporary folder and the message of an error.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

#include "core/errors.h"

namespace wmfc::test {

// A fresh folder under the system temp dir, removed at the end of the test. mkdtemp makes a
// new folder every time: a name made of the process id and a counter could be one that an
// earlier process with the same id left behind (a killed test), whose files the test would find.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "wmfc-test") {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error("TempDir: cannot make a folder from " + pattern);
    }
    path = pattern;
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const auto file = path / name;
    std::filesystem::create_directories(file.parent_path());
    std::ofstream(file, std::ios::binary) << text;
    return file;
  }
};

// The message of the wmfc::Error that `f` throws, or "(no error)".
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const wmfc::Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace wmfc::test

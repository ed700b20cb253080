// Replays files through the fuzz targets without libFuzzer (normal build, gcc, no sanitizer):
//   wmfc_fuzz_replay TARGET FILE_OR_FOLDER...
// Every file (folders: every file in them, sorted) goes through TARGET once; a crash, an abort
// of a fuzz invariant or an escaped exception fails the run. ctest runs it on fuzz/corpus/TARGET
// and fuzz/regressions/TARGET (the inputs of fixed findings), so CI keeps them fixed.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"

namespace wmfc::fuzz {
std::vector<std::pair<std::string, Entry>>& targets() {
  static std::vector<std::pair<std::string, Entry>> all;
  return all;
}
}  // namespace wmfc::fuzz

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using wmfc::fuzz::targets;
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s TARGET FILE_OR_FOLDER...\ntargets:", argv[0]);
    for (const auto& [name, entry] : targets())
      std::fprintf(stderr, " %s", name.c_str());
    std::fprintf(stderr, "\n");
    return 2;
  }
  const auto target = std::find_if(targets().begin(), targets().end(),
                                   [&](const auto& t) { return t.first == argv[1]; });
  if (target == targets().end()) {
    std::fprintf(stderr, "%s: no fuzz target '%s'\n", argv[0], argv[1]);
    return 2;
  }
  std::vector<fs::path> files;
  for (int i = 2; i < argc; ++i) {
    if (fs::is_directory(argv[i])) {
      for (const auto& e : fs::directory_iterator(argv[i]))
        if (e.is_regular_file()) files.push_back(e.path());
    } else if (fs::exists(argv[i])) {
      files.emplace_back(argv[i]);
    }
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    target->second(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%s: %zu inputs replayed, no crash\n", argv[1], files.size());
  return 0;
}

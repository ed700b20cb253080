// Artifact files: atomic writes, format versions and content hashes.
//
// Every file wmfc writes goes through `atomic_write*`: the bytes go to a temporary file in the
// same folder, are flushed, and the temporary is renamed over the target, so a reader sees the
// old file or the new one, never half of one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace wmfc {

// Writes `content` to `path` atomically (parent folders are created).
void atomic_write_text(const std::filesystem::path& path, std::string_view content);

// Calls `write(tmp)` with a temporary path in the same folder (same extension as `path`), named
// ".STEM.tmp-PID-HEX.EXT" after the writing process, then renames it to `path`. If `write`
// throws, the temporary is removed and `path` is untouched. The first write of a process into a
// folder also removes the temporaries there that killed processes left
// (remove_killed_temporaries).
void atomic_write_with(const std::filesystem::path& path,
                       const std::function<void(const std::filesystem::path& tmp)>& write);

// Removes the temporaries of atomic writes in `folder` (not below it) whose writing process no
// longer exists; those of live processes, this one included, stay. The number removed.
int remove_killed_temporaries(const std::filesystem::path& folder);

// Puts the folder `fresh` in the place of the folder `target` (which may not exist yet) and
// removes the old one. On Linux the two are swapped in one step (renameat2 RENAME_EXCHANGE), so
// a reader or a kill -9 at any moment finds `target` holding the old or the new folder, never
// neither. RuntimeError naming `target` when it cannot be replaced.
void replace_folder(const std::filesystem::path& fresh, const std::filesystem::path& target);

// Reads a whole file; DataError naming the file if it cannot be read.
std::string read_text(const std::filesystem::path& path);

// Refuses an artifact written by a newer wmfc: DataError "<file>: format version N is newer
// than this wmfc reads (M)". Older versions are accepted (readers upgrade them).
void check_format_version(const std::filesystem::path& file, const std::string& kind, int found,
                          int supported);

// 64-bit FNV-1a content hash, as 16 lowercase hex digits. Stable across runs and machines.
class Hasher {
 public:
  Hasher& update(const void* data, std::size_t size);
  Hasher& update(std::string_view text) { return update(text.data(), text.size()); }
  std::uint64_t value() const { return state_; }
  std::string hex() const;

 private:
  std::uint64_t state_ = 0xcbf29ce484222325ULL;
};

std::string hash_text(std::string_view text);
// Hash of a file's bytes (a folder: of its sorted file names and their bytes).
std::string hash_file(const std::filesystem::path& path);

}  // namespace wmfc

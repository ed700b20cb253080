#include "core/artifacts.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <system_error>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include "core/errors.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// ".STEM.tmp-PID-HEX.EXT": the writer's process id, so that a later run can tell the
// temporaries of killed writers from those of writers still at work.
fs::path temporary_beside(const fs::path& path) {
  static thread_local std::mt19937_64 engine{std::random_device{}()};
  std::ostringstream name;
  name << "." << path.stem().string() << ".tmp-" << ::getpid() << "-" << std::hex << engine()
       << path.extension().string();
  return path.parent_path() / name.str();
}

// The writer's process id in a temporary's name, or 0 when the name is not one of ours.
pid_t temporary_writer(const std::string& name) {
  if (name.empty() || name.front() != '.') return 0;
  const auto at = name.find(".tmp-");
  if (at == std::string::npos || at == 0) return 0;
  std::size_t i = at + 5;
  long long pid = 0;
  const std::size_t digits_from = i;
  while (i < name.size() && name[i] >= '0' && name[i] <= '9' && i - digits_from < 10) {
    pid = pid * 10 + (name[i] - '0');
    ++i;
  }
  if (i == digits_from || i >= name.size() || name[i] != '-' || pid < 1) return 0;
  return static_cast<pid_t>(pid);
}

// Each folder once per process: the first atomic write into it removes what killed writers left.
void remove_killed_temporaries_once(const fs::path& folder) {
  static std::mutex mutex;
  static std::set<std::string> cleaned;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!cleaned.insert(fs::absolute(folder).lexically_normal().string()).second) return;
  }
  remove_killed_temporaries(folder);
}

// fsync the file so that a crash after rename cannot leave an empty target. Some file systems
// report a full disk only here (delayed allocation): that is an error naming `target`.
void sync_file(const fs::path& path, const fs::path& target) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;  // a folder artifact (frame folder) or a file already gone
  const int failed = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (failed != 0 && error != EINVAL) {  // EINVAL: a special file that cannot be synced
    throw RuntimeError(target.string() + ": cannot write: " + std::strerror(error));
  }
}

}  // namespace

void atomic_write_with(const fs::path& path,
                       const std::function<void(const fs::path& tmp)>& write) {
  const fs::path parent = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw RuntimeError(parent.string() + ": cannot create folder: " + ec.message());
  remove_killed_temporaries_once(parent);
  const fs::path tmp = temporary_beside(parent / path.filename());
  try {
    write(tmp);
    if (!fs::exists(tmp)) throw RuntimeError(path.string() + ": writer produced no file");
    sync_file(tmp, path);
    if (fs::is_directory(path) && fs::is_directory(tmp)) {
      replace_folder(tmp, path);
    } else {
      fs::rename(tmp, path);
    }
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

int remove_killed_temporaries(const fs::path& folder) {
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const pid_t pid = temporary_writer(entry.path().filename().string());
    if (pid == 0 || pid == ::getpid()) continue;
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;  // alive, or not ours to judge
    std::error_code gone;
    if (fs::remove_all(entry.path(), gone) > 0 && !gone) ++removed;
  }
  return removed;
}

void replace_folder(const fs::path& fresh, const fs::path& target) {
  if (!fs::exists(target)) {
    fs::rename(fresh, target);
    return;
  }
  // Linux: swap the two names in one step; `fresh` then names the old folder.
  if (::renameat2(AT_FDCWD, fresh.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) == 0) {
    fs::remove_all(fresh);
    return;
  }
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) {
    throw RuntimeError(target.string() + ": cannot replace with " + fresh.string() + ": " +
                       std::strerror(errno));
  }
  // No exchange on this file system: the old folder moves aside first (a kill between the two
  // renames leaves it there, under `fresh`'s name with ".old").
  const fs::path old = fresh.string() + ".old";
  fs::remove_all(old);
  fs::rename(target, old);
  fs::rename(fresh, target);
  fs::remove_all(old);
}

void atomic_write_text(const fs::path& path, std::string_view content) {
  atomic_write_with(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) throw RuntimeError(path.string() + ": cannot write: " + std::strerror(errno));
  });
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path.string() + ": cannot open file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void check_format_version(const fs::path& file, const std::string& kind, int found, int supported) {
  if (found > supported) {
    throw DataError(file.string() + ": " + kind + " format version " + std::to_string(found) +
                    " is newer than this wmfc reads (" + std::to_string(supported) + ")");
  }
  if (found < 1) {
    throw DataError(file.string() + ": " + kind + " has no valid format version");
  }
}

Hasher& Hasher::update(const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::uint64_t h = state_;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= bytes[i];
    h *= 0x100000001b3ULL;
  }
  state_ = h;
  return *this;
}

std::string Hasher::hex() const {
  char buffer[17];
  std::snprintf(buffer, sizeof(buffer), "%016llx", static_cast<unsigned long long>(state_));
  return buffer;
}

std::string hash_text(std::string_view text) {
  return Hasher().update(text).hex();
}

std::string hash_file(const fs::path& path) {
  Hasher hasher;
  auto add_file = [&](const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw DataError(file.string() + ": cannot open file");
    std::vector<char> buffer(1 << 16);
    while (in) {
      in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      hasher.update(buffer.data(), static_cast<std::size_t>(in.gcount()));
    }
  };
  if (fs::is_directory(path)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(path)) {
      if (entry.is_regular_file()) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& file : files) {
      hasher.update(file.filename().string());
      add_file(file);
    }
  } else {
    add_file(path);
  }
  return hasher.hex();
}

}  // namespace wmfc

#include "core/artifacts.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <set>

#include "core/errors.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::error_of;
using wmfc::test::TempDir;

TEST(Artifacts, AtomicWriteCreatesFoldersAndReplaces) {
  TempDir dir;
  const auto file = dir.path / "a" / "b" / "out.json";
  wmfc::atomic_write_text(file, "one");
  EXPECT_EQ(wmfc::read_text(file), "one");
  wmfc::atomic_write_text(file, "two");
  EXPECT_EQ(wmfc::read_text(file), "two");
  // No temporary left behind.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(file.parent_path()))
    ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(Artifacts, InterruptedWriteLeavesTheOldFileIntact) {
  TempDir dir;
  const auto file = dir.path / "best.pt";
  wmfc::atomic_write_text(file, "good checkpoint");
  EXPECT_THROW(wmfc::atomic_write_with(file,
                                       [](const fs::path& tmp) {
                                         std::ofstream(tmp) << "half a checkp";
                                         throw wmfc::RuntimeError("killed mid-write");
                                       }),
               wmfc::RuntimeError);
  EXPECT_EQ(wmfc::read_text(file), "good checkpoint");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path))
    ++entries;
  EXPECT_EQ(entries, 1) << "the temporary must be removed";
}

// A write that the file system refuses (here: the file-size limit, as a full disk would) is an
// error naming the file and the reason, and the previous artifact stays as it was.
TEST(Artifacts, RefusedWriteNamesTheFileAndKeepsTheOldOne) {
  TempDir dir;
  const auto file = dir.path / "bands.json";
  wmfc::atomic_write_text(file, "old");
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto previous = ::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of the signal
  rlimit small = saved;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string message =
      error_of([&] { wmfc::atomic_write_text(file, std::string(1 << 20, 'x')); });
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::signal(SIGXFSZ, previous);
  EXPECT_EQ(message, file.string() + ": cannot write: File too large");
  EXPECT_EQ(wmfc::read_text(file), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 1);
}

TEST(Artifacts, ReplaceFolderSwapsTheNewFolderIn) {
  TempDir dir;
  const auto target = dir.path / "data";
  const auto fresh = dir.path / ".data.partial";
  dir.write(".data.partial/manifest.yaml", "new");
  wmfc::replace_folder(fresh, target);  // no target yet: a rename
  EXPECT_EQ(wmfc::read_text(target / "manifest.yaml"), "new");
  dir.write(".data.partial/manifest.yaml", "newer");
  dir.write(".data.partial/videos/a.mp4", "a");
  wmfc::replace_folder(fresh, target);
  EXPECT_EQ(wmfc::read_text(target / "manifest.yaml"), "newer");
  EXPECT_EQ(wmfc::read_text(target / "videos/a.mp4"), "a");
  EXPECT_FALSE(fs::exists(fresh));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 1);
}

TEST(Artifacts, TemporaryKeepsTheExtension) {
  TempDir dir;
  fs::path seen;
  wmfc::atomic_write_with(dir.path / "video.mp4", [&](const fs::path& tmp) {
    seen = tmp;
    std::ofstream(tmp) << "x";
  });
  EXPECT_EQ(seen.extension(), ".mp4");
  EXPECT_EQ(seen.parent_path(), dir.path);
  EXPECT_TRUE(fs::exists(dir.path / "video.mp4"));
}

TEST(Artifacts, FormatVersionNewerIsRefused) {
  EXPECT_NO_THROW(wmfc::check_format_version("bands.json", "bands", 1, 2));
  EXPECT_EQ(error_of([] { wmfc::check_format_version("bands.json", "bands", 3, 2); }),
            "bands.json: bands format version 3 is newer than this wmfc reads (2)");
}

TEST(Artifacts, HashIsFnv1a) {
  // FNV-1a 64 reference values.
  EXPECT_EQ(wmfc::hash_text(""), "cbf29ce484222325");
  EXPECT_EQ(wmfc::hash_text("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(wmfc::hash_text("foobar"), "85944171f73967e8");
}

TEST(Artifacts, FileHashFollowsContent) {
  TempDir dir;
  const auto a = dir.write("a.bin", "same bytes");
  const auto b = dir.write("b.bin", "same bytes");
  const auto c = dir.write("c.bin", "other bytes");
  EXPECT_EQ(wmfc::hash_file(a), wmfc::hash_file(b));
  EXPECT_NE(wmfc::hash_file(a), wmfc::hash_file(c));
  EXPECT_EQ(error_of([&] { wmfc::hash_file(dir.path / "missing"); }),
            (dir.path / "missing").string() + ": cannot open file");
}

// The temporaries of killed writers (their process is gone) are removed by the next process
// that writes into the folder; a live writer's, old-style names and other files stay.
TEST(Artifacts, NextWriteRemovesTemporariesOfKilledWriters) {
  TempDir dir;
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ASSERT_GT(dead, 0);
  ASSERT_EQ(::waitpid(dead, nullptr, 0), dead);  // reaped: no such process any more
  const pid_t alive = ::getppid();
  const std::string d = std::to_string(dead), a = std::to_string(alive);
  for (const std::string& name :
       std::vector<std::string>{".best.tmp-" + d + "-1f2e.pt", ".metrics.tmp-" + d + "-9.csv",
                                ".best.tmp-" + a + "-77.pt", ".best.tmp-a1b2c3.pt", "best.pt",
                                ".tmp-" + d + "-1.pt", "x.tmp-" + d + "-1.pt"})
    dir.write(name, "x");
  fs::create_directories(dir.path / (".frames.tmp-" + d + "-4") / "inner");
  EXPECT_EQ(wmfc::remove_killed_temporaries(dir.path), 3);
  std::set<std::string> left;
  for (const auto& e : fs::directory_iterator(dir.path))
    left.insert(e.path().filename().string());
  EXPECT_EQ(left,
            (std::set<std::string>{".best.tmp-" + a + "-77.pt", ".best.tmp-a1b2c3.pt", "best.pt",
                                   ".tmp-" + d + "-1.pt", "x.tmp-" + d + "-1.pt"}));
  // Through an atomic write into a fresh folder (each folder is cleaned once per process).
  const fs::path run = dir.path / "run";
  fs::create_directories(run);
  std::ofstream(run / (".last.tmp-" + d + "-5.pt")) << "half";
  wmfc::atomic_write_text(run / "metrics.csv", "epoch\n");
  EXPECT_FALSE(fs::exists(run / (".last.tmp-" + d + "-5.pt")));
  EXPECT_EQ(wmfc::read_text(run / "metrics.csv"), "epoch\n");
}

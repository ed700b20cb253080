#include "core/artifacts.h"

#include <gtest/gtest.h>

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

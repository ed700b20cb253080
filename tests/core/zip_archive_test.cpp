#include "core/zip_archive.h"

#include <gtest/gtest.h>
#include <torch/nn/module.h>
#include <torch/serialize.h>

#include <sstream>

namespace {

// A small LibTorch archive as `OutputArchive::save_to` writes a checkpoint: a tensor and text.
std::string small_archive() {
  torch::serialize::OutputArchive archive;
  archive.write("weights", torch::arange(16, torch::kFloat32));
  archive.write("kind", c10::IValue(std::string("wmfc-zip-archive-test-marker")));
  std::ostringstream out;
  archive.save_to(out);
  return out.str();
}

// The values of `small_archive()`, read back from `bytes`; throws what LibTorch throws.
bool reads_the_same(const std::string& bytes) {
  torch::serialize::InputArchive archive;
  archive.load_from(bytes.data(), bytes.size());
  torch::Tensor weights;
  c10::IValue kind;
  archive.read("weights", weights);
  archive.read("kind", kind);
  return weights.equal(torch::arange(16, torch::kFloat32)) && kind.isString() &&
         kind.toStringRef() == "wmfc-zip-archive-test-marker";
}

bool ends_with(const std::string& text, const std::string& tail) {
  return text.size() >= tail.size() &&
         text.compare(text.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace

TEST(ZipArchive, Crc32MatchesTheStandardCheckValue) {
  // The check value of CRC-32/ISO-HDLC (the zip and zlib CRC) for "123456789".
  EXPECT_EQ(wmfc::crc32_of("123456789"), 0xCBF43926u);
  EXPECT_EQ(wmfc::crc32_of(""), 0u);
}

TEST(ZipArchive, IntactLibTorchArchivePasses) {
  const std::string bytes = small_archive();
  EXPECT_EQ(wmfc::zip_archive_damage(bytes), std::nullopt);
  EXPECT_TRUE(reads_the_same(bytes));
}

TEST(ZipArchive, AlteredRecordFailsItsCrc) {
  std::string bytes = small_archive();
  const auto at = bytes.find("wmfc-zip-archive-test-marker");
  ASSERT_NE(at, std::string::npos);  // the pickle stores the text as it is
  bytes[at] = 'W';
  const auto damage = wmfc::zip_archive_damage(bytes);
  ASSERT_TRUE(damage.has_value());
  EXPECT_EQ(damage->rfind("record '", 0), 0u) << *damage;
  EXPECT_TRUE(ends_with(*damage, "/data.pkl' fails its CRC-32 check (the file was altered)"))
      << *damage;
}

TEST(ZipArchive, EveryCutIsRefused) {
  const std::string bytes = small_archive();
  for (std::size_t size = 0; size < bytes.size(); ++size) {
    ASSERT_TRUE(wmfc::zip_archive_damage(std::string_view(bytes).substr(0, size)).has_value())
        << "an archive cut to " << size << " of " << bytes.size() << " bytes was accepted";
  }
  EXPECT_EQ(wmfc::zip_archive_damage("PK"), "not a zip archive (too short, or cut off)");
  EXPECT_EQ(wmfc::zip_archive_damage(std::string(100, 'x')),
            "not a zip archive (no end-of-central-directory record: not a checkpoint, or cut off)");
}

TEST(ZipArchive, ShiftedOffsetsAndOtherMethodsAreRefused) {
  const std::string bytes = small_archive();
  // One byte lost at the start: every offset the (zip64) directory records is one byte off.
  EXPECT_EQ(wmfc::zip_archive_damage(bytes.substr(1)),
            "zip64 end-of-central-directory record missing or damaged");
  // Method 12 (bzip2) in the first directory entry.
  std::string bzip2 = bytes;
  const auto entry = bzip2.find("PK\x01\x02");
  ASSERT_NE(entry, std::string::npos);
  bzip2[entry + 10] = 12;
  const auto damage = wmfc::zip_archive_damage(bzip2);
  ASSERT_TRUE(damage.has_value());
  EXPECT_TRUE(ends_with(*damage,
                        "uses compression method 12 (checkpoints store or deflate their "
                        "records)"))
      << *damage;
}

// A checkpoint holds deflated TorchScript code records: intact, it passes; a byte altered inside
// a deflated record is refused.
TEST(ZipArchive, DeflatedRecordsAreInflatedAndChecked) {
  // A module with many parameters, as a world model has: the code record that lists them is
  // long enough for the writer to deflate it.
  torch::nn::Module module;
  for (int i = 0; i < 40; ++i)
    module.register_parameter("weight_" + std::to_string(i), torch::zeros({2}));
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model;
  module.save(model);
  archive.write("model", model);
  std::ostringstream out;
  archive.save_to(out);
  const std::string bytes = out.str();
  ASSERT_EQ(wmfc::zip_archive_damage(bytes), std::nullopt);
  // The first deflated record: method 8 in a directory entry.
  std::size_t entry = bytes.find("PK\x01\x02");
  while (entry != std::string::npos && bytes[entry + 10] != 8)
    entry = bytes.find("PK\x01\x02", entry + 1);
  ASSERT_NE(entry, std::string::npos) << "no deflated record in the archive";
  const auto local = static_cast<std::size_t>(static_cast<unsigned char>(bytes[entry + 42])) |
                     static_cast<std::size_t>(static_cast<unsigned char>(bytes[entry + 43])) << 8;
  const std::size_t name_length = static_cast<unsigned char>(bytes[local + 26]);
  const std::size_t extra_length =
      static_cast<unsigned char>(bytes[local + 28]) |
      static_cast<std::size_t>(static_cast<unsigned char>(bytes[local + 29])) << 8;
  std::string damaged = bytes;
  damaged[local + 30 + name_length + extra_length + 3] ^= 0x20;
  const auto damage = wmfc::zip_archive_damage(damaged);
  ASSERT_TRUE(damage.has_value());
  EXPECT_TRUE(ends_with(*damage, "fails its CRC-32 check (the file was altered)") ||
              ends_with(*damage, "its compressed bytes are damaged"))
      << *damage;
}

// Whatever one flipped byte does, an archive the check accepts still reads the values it was
// written with, or LibTorch refuses it with an error: no byte that matters goes unchecked.
TEST(ZipArchive, EveryAcceptedSingleByteFlipReadsTheSameValues) {
  const std::string bytes = small_archive();
  int refused = 0;
  for (std::size_t at = 0; at < bytes.size(); ++at) {
    std::string flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x5a);
    if (wmfc::zip_archive_damage(flipped)) {
      ++refused;
      continue;
    }
    bool same = false;
    try {
      same = reads_the_same(flipped);
    } catch (const std::exception&) {
      same = true;  // refused by LibTorch with an error: not a silent change
    }
    EXPECT_TRUE(same) << "a flip at byte " << at << " was accepted and changed a value";
  }
  // The records' bytes are most of the archive.
  EXPECT_GT(refused, static_cast<int>(bytes.size() / 2));
}

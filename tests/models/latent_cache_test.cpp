#include "models/latent_cache.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/tensor.h"
#include "core/video.h"
#include "models/native_tokenizer.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::CacheStatus;
using wmfc::LatentCache;
using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

std::shared_ptr<wmfc::Tokenizer> tokenizer(std::uint64_t seed) {
  torch::manual_seed(seed);
  return std::make_shared<wmfc::NativeTokenizer>(wmfc::NativeAutoencoder(
      wmfc::NativeAutoencoderOptions().latent_channels(4).widths({8, 8, 8}).blocks({0, 1, 0})));
}

// A lossless frame-folder video: `n` frames of a moving bright square, 96x64.
fs::path write_video(const fs::path& folder, int n, int offset = 0) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < n; ++i) {
    cv::Mat frame(64, 96, CV_8UC3, cv::Scalar(40, 80, 120));
    cv::rectangle(frame, cv::Rect(4 + 6 * i + offset, 10, 20, 20), cv::Scalar(250, 250, 250), -1);
    frames.push_back(frame);
  }
  wmfc::write_video(folder, frames, 10);
  return folder;
}

wmfc::VideoReadOptions read_at(int width, int height) {
  wmfc::VideoReadOptions r;
  r.width = width;
  r.height = height;
  return r;
}

struct Fixture {
  TempDir dir;
  wmfc::ManifestEntry entry;
  wmfc::CacheOptions options;
  Fixture() {
    entry.id = "video/0";  // not a safe file name on purpose
    entry.path = write_video(dir.path / "videos" / "v0", 5);
    entry.fps = 10;
    options.dir = dir.path / "cache";
    options.batch_size = 2;  // several tokenizer calls per video
  }
};

}  // namespace

TEST(LatentCache, MissThenHitWithTheTokenizersLatents) {
  Fixture f;
  auto tok = tokenizer(1);
  LatentCache cache(f.options, tok, read_at(64, 32));
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kMissing);
  const torch::Tensor first = cache.latents(f.entry);
  EXPECT_EQ(first.sizes(), (std::vector<std::int64_t>{5, 4, 2, 4}));
  EXPECT_EQ(cache.stats().misses, 1);
  EXPECT_EQ(cache.stats().frames_encoded, 5);
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kHit);

  const torch::Tensor second = cache.latents(f.entry);
  EXPECT_EQ(cache.stats().hits, 1);
  EXPECT_EQ(cache.stats().frames_encoded, 5);
  EXPECT_TRUE(torch::equal(first, second));

  // The stored latents are what the tokenizer gives for the frames at model resolution.
  torch::NoGradGuard no_grad;
  auto read = read_at(64, 32);
  read.fps = 10;
  const auto clip = wmfc::read_video(f.entry.path, read);
  EXPECT_TRUE(
      torch::allclose(second, tok->encode(wmfc::frames_to_tensor(clip.frames)), 1e-5, 1e-6));

  const fs::path file = cache.file_for(f.entry, cache.key_for(f.entry));
  EXPECT_EQ(file.filename(), "video_0.latent");
  EXPECT_EQ(file.parent_path().filename(), "64x32-skip1-trim0-f32");
  EXPECT_EQ(file.parent_path().parent_path().filename(), tok->content_hash());
  EXPECT_TRUE(fs::exists(file));
}

TEST(LatentCache, NewTokenizerIsAMiss) {
  Fixture f;
  LatentCache a(f.options, tokenizer(1), read_at(64, 32));
  const torch::Tensor za = a.latents(f.entry);
  LatentCache b(f.options, tokenizer(2), read_at(64, 32));
  EXPECT_EQ(b.status(f.entry), CacheStatus::kMissing);
  const torch::Tensor zb = b.latents(f.entry);
  EXPECT_EQ(b.stats().misses, 1);
  EXPECT_FALSE(torch::allclose(za, zb));
  // The first tokenizer's entry is still valid.
  LatentCache again(f.options, tokenizer(1), read_at(64, 32));
  EXPECT_TRUE(torch::equal(again.latents(f.entry), za));
  EXPECT_EQ(again.stats().hits, 1);
}

TEST(LatentCache, ChangedVideoIsStaleAndRebuilt) {
  Fixture f;
  LatentCache cache(f.options, tokenizer(1), read_at(64, 32));
  const torch::Tensor before = cache.latents(f.entry);
  fs::remove_all(f.entry.path);
  write_video(f.entry.path, 5, 3);  // same id and path, other content
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kStale);
  const torch::Tensor after = cache.latents(f.entry);
  EXPECT_EQ(cache.stats().rebuilt, 1);
  EXPECT_FALSE(torch::allclose(before, after));
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kHit);
}

// A recording's image topic is a key: an entry whose manifest names another topic of the same
// bag is stale, never the other topic's latents; the topic survives the file's header.
TEST(LatentCache, TheTopicOfARecordingIsAKey) {
  Fixture f;
  LatentCache cache(f.options, tokenizer(1), read_at(64, 32));
  wmfc::LatentKey key = cache.key_for(f.entry);
  EXPECT_EQ(key.topic, "");
  key.topic = "/camera/a";
  const fs::path file = cache.file_for(f.entry, key);
  fs::create_directories(file.parent_path());
  wmfc::write_latent_file(file, {key, f.entry.id, torch::zeros({5, 4, 2, 4})});
  CacheStatus status = CacheStatus::kMissing;
  EXPECT_EQ(wmfc::read_latent_file(file, &status).key.topic, "/camera/a");
  EXPECT_EQ(status, CacheStatus::kHit);
  f.entry.topic = "/camera/a";
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kHit);
  f.entry.topic = "/camera/b";
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kStale);
  f.entry.topic.clear();
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kStale);
}

TEST(LatentCache, ResolutionSkipAndTrimAreKeys) {
  Fixture f;
  auto tok = tokenizer(1);
  LatentCache small(f.options, tok, read_at(64, 32));
  small.latents(f.entry);
  LatentCache large(f.options, tok, read_at(96, 64));
  EXPECT_EQ(large.status(f.entry), CacheStatus::kMissing);
  EXPECT_EQ(large.latents(f.entry).sizes(), (std::vector<std::int64_t>{5, 4, 4, 6}));
  auto skipped = read_at(64, 32);
  skipped.skip = 2;
  skipped.max_frames = 2;
  LatentCache sparse(f.options, tok, skipped);
  EXPECT_EQ(sparse.status(f.entry), CacheStatus::kMissing);
  EXPECT_EQ(sparse.latents(f.entry).size(0), 2);
  EXPECT_EQ(small.status(f.entry), CacheStatus::kHit);
}

TEST(LatentCache, CorruptFilesAreDetectedAndRebuilt) {
  Fixture f;
  LatentCache cache(f.options, tokenizer(1), read_at(64, 32));
  const torch::Tensor good = cache.latents(f.entry);
  const fs::path file = cache.file_for(f.entry, cache.key_for(f.entry));
  const auto size = fs::file_size(file);

  // Truncated: the size check fails.
  fs::resize_file(file, size - 3);
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kCorrupt);
  EXPECT_TRUE(torch::equal(cache.latents(f.entry), good));
  EXPECT_EQ(cache.stats().rebuilt, 1);
  EXPECT_EQ(fs::file_size(file), size);

  // One flipped payload byte: the payload hash fails.
  {
    std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(size - 5));
    io.put('\x7f');
  }
  std::string problem;
  CacheStatus status;
  wmfc::read_latent_file(file, &status, &problem);
  EXPECT_EQ(status, CacheStatus::kCorrupt);
  EXPECT_EQ(problem, "payload hash mismatch");
  EXPECT_TRUE(torch::equal(cache.latents(f.entry), good));
  EXPECT_EQ(cache.stats().rebuilt, 2);

  // Not a latent file at all.
  std::ofstream(file, std::ios::binary) << "garbage";
  EXPECT_EQ(cache.status(f.entry), CacheStatus::kCorrupt);
  EXPECT_TRUE(torch::equal(cache.latents(f.entry), good));
  EXPECT_EQ(cache.stats().rebuilt, 3);
  EXPECT_EQ(cache.stats().hits, 0);
}

TEST(LatentCache, Float16StorageHalvesThePayload) {
  Fixture f;
  auto tok = tokenizer(1);
  LatentCache full(f.options, tok, read_at(64, 32));
  const torch::Tensor z32 = full.latents(f.entry);
  auto half_options = f.options;
  half_options.fp16 = true;
  LatentCache half(half_options, tok, read_at(64, 32));
  EXPECT_EQ(half.status(f.entry), CacheStatus::kMissing);  // the dtype is part of the key
  const torch::Tensor encoded = half.latents(f.entry);
  const torch::Tensor z16 = half.latents(f.entry);
  EXPECT_EQ(half.stats().hits, 1);
  EXPECT_EQ(z16.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::equal(encoded, z16));  // a miss returns what later hits return
  EXPECT_TRUE(torch::allclose(z16, z32, 1e-3, 1e-3));
  const auto payload32 = z32.numel() * 4, payload16 = z32.numel() * 2;
  EXPECT_EQ(fs::file_size(full.file_for(f.entry, full.key_for(f.entry))) -
                fs::file_size(half.file_for(f.entry, half.key_for(f.entry))),
            static_cast<std::uintmax_t>(payload32 - payload16));
}

TEST(LatentCache, EnsureEncodesOnlyWhatIsMissing) {
  Fixture f;
  wmfc::ManifestEntry other;
  other.id = "v1";
  other.path = write_video(f.dir.path / "videos" / "v1", 3);
  other.fps = 10;
  LatentCache cache(f.options, tokenizer(1), read_at(64, 32));
  cache.latents(f.entry);
  const auto stats = cache.ensure({&f.entry, &other});
  EXPECT_EQ(stats.hits, 1);
  EXPECT_EQ(stats.misses, 1);
  EXPECT_EQ(stats.frames_encoded, 3);
  const auto again = cache.ensure({&f.entry, &other});
  EXPECT_EQ(again.hits, 2);
  EXPECT_EQ(again.frames_encoded, 0);
  EXPECT_EQ(cache.stats().misses, 2);
}

TEST(LatentCache, RefusesNewerFormatAndBadResolution) {
  Fixture f;
  LatentCache cache(f.options, tokenizer(1), read_at(64, 32));
  cache.latents(f.entry);
  const fs::path file = cache.file_for(f.entry, cache.key_for(f.entry));
  std::string bytes = wmfc::read_text(file);
  const auto at_version = bytes.find("\"format_version\":1");
  ASSERT_NE(at_version, std::string::npos);
  bytes[at_version + 17] = '9';
  std::ofstream(file, std::ios::binary) << bytes;
  EXPECT_EQ(error_of([&] { cache.latents(f.entry); }),
            file.string() + ": latent cache format version 9 is newer than this wmfc reads (1)");
  EXPECT_EQ(error_of([&] { LatentCache(f.options, tokenizer(1), read_at(100, 32)); }),
            "latent cache: image size 100x32 (width x height) is not divisible by 16; use a "
            "resolution whose width and height are multiples of 16, e.g. 96x32");
}

// NaN or Inf latents: an entry holding them (its hash intact) is corrupt and re-encoded; a
// tokenizer that produces them is a DataError naming the video, and nothing is stored.
TEST(LatentCache, NonFiniteLatentsAreCorruptAndNeverStored) {
  Fixture f;
  LatentCache cache(f.options, tokenizer(1), read_at(64, 32));
  const torch::Tensor good = cache.latents(f.entry);
  const fs::path file = cache.file_for(f.entry, cache.key_for(f.entry));
  wmfc::LatentFile poisoned;
  poisoned.key = cache.key_for(f.entry);
  poisoned.video_id = f.entry.id;
  poisoned.latents = good.clone();
  poisoned.latents.view(-1)[0] = std::numeric_limits<float>::quiet_NaN();
  poisoned.latents.view(-1)[7] = std::numeric_limits<float>::infinity();
  wmfc::write_latent_file(file, poisoned);
  std::string problem;
  CacheStatus status;
  wmfc::read_latent_file(file, &status, &problem);
  EXPECT_EQ(status, CacheStatus::kCorrupt);
  EXPECT_EQ(problem, "2 latent values are NaN or Inf");
  EXPECT_TRUE(torch::equal(cache.latents(f.entry), good));
  EXPECT_EQ(cache.stats().rebuilt, 1);

  torch::manual_seed(1);
  wmfc::NativeAutoencoder broken(
      wmfc::NativeAutoencoderOptions().latent_channels(4).widths({8, 8, 8}).blocks({0, 1, 0}));
  {
    torch::NoGradGuard no_grad;
    broken->parameters().front().fill_(std::numeric_limits<float>::quiet_NaN());
  }
  wmfc::CacheOptions elsewhere = f.options;
  elsewhere.dir = f.dir.path / "cache-broken";
  LatentCache broken_cache(elsewhere, std::make_shared<wmfc::NativeTokenizer>(broken),
                           read_at(64, 32));
  EXPECT_EQ(error_of([&] { broken_cache.latents(f.entry); }),
            f.entry.path.string() +
                ": the tokenizer gave NaN or Inf latents (video video/0); nothing was written to "
                "the cache");
  EXPECT_FALSE(fs::exists(broken_cache.file_for(f.entry, broken_cache.key_for(f.entry))));
}

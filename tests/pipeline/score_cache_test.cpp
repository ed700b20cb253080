#include "pipeline/score_cache.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/artifacts.h"
#include "pipeline/shard.h"
#include "tests/core/test_util.h"

namespace {

namespace fs = std::filesystem;
using wmfc::test::TempDir;

wmfc::ManifestEntry scored_video(const std::string& id) {
  wmfc::ManifestEntry entry;
  entry.id = id;
  return entry;
}

wmfc::LatentKey video_key(const std::string& video_hash) {
  wmfc::LatentKey key;
  key.tokenizer_hash = "00000000000000aa";
  key.video_hash = video_hash;
  key.width = 256;
  key.height = 144;
  key.trim_frames = 100;
  return key;
}

std::string both_models_scores() {
  return wmfc::pack_scores({{{"latent_pred_error", {0.25, 0.5}}, {"frame_stats", {3.0, 4.0}}},
                            {{"latent_pred_error", {0.75, 1e-300}}, {"frame_stats", {5.0, 6.0}}}});
}

std::string identity_of(const TempDir& dir, const std::string& bands_text,
                        const std::vector<std::string>& metrics) {
  wmfc::Bands bands;
  bands.file = dir.write("bands.json", bands_text);
  return wmfc::scoring_identity(bands, metrics, wmfc::InferencePrecision::kFloat32);
}

TEST(ScoreCache, GivesBackWhatWasStoredForTheSameIdentityAndVideo) {
  TempDir dir;
  const std::string identity = identity_of(dir, "{\"bands\": 1}", {"latent_pred_error"});
  wmfc::ScoreCache cache(dir.path / "scores", identity);
  const wmfc::ManifestEntry video = scored_video("st01/v7");
  EXPECT_FALSE(cache.read(video, video_key("1111111111111111")));
  cache.write(video, video_key("1111111111111111"), both_models_scores());
  // The folder is named by the identity, the file by the video id made safe for a file name.
  EXPECT_EQ(cache.file_for(video),
            dir.path / "scores" / wmfc::hash_text(identity) / "st01_v7.scores");
  EXPECT_TRUE(fs::is_regular_file(cache.file_for(video)));

  wmfc::ScoreCache again(dir.path / "scores", identity);
  EXPECT_EQ(again.read(video, video_key("1111111111111111")), both_models_scores());
  EXPECT_EQ(again.hits(), 1);
}

TEST(ScoreCache, AnotherVideoOrIdentityIsStale) {
  TempDir dir;
  const std::string identity = identity_of(dir, "{\"bands\": 1}", {"latent_pred_error"});
  wmfc::ScoreCache cache(dir.path / "scores", identity);
  const wmfc::ManifestEntry video = scored_video("v1");
  cache.write(video, video_key("1111111111111111"), both_models_scores());

  // The video changed (its content hash), or another data set's video of the same id.
  EXPECT_FALSE(cache.read(video, video_key("2222222222222222")));
  wmfc::LatentKey other_resolution = video_key("1111111111111111");
  other_resolution.width = 512;
  EXPECT_FALSE(cache.read(video, other_resolution));
  EXPECT_EQ(cache.hits(), 0);

  // Other bands (recalibrated models), other metrics or another decoder precision: another folder.
  wmfc::Bands bands;
  bands.file = dir.path / "bands.json";
  const std::string recalibrated = identity_of(dir, "{\"bands\": 2}", {"latent_pred_error"});
  EXPECT_NE(recalibrated, identity);
  EXPECT_NE(identity_of(dir, "{\"bands\": 1}", {"latent_pred_error", "frame_stats"}), identity);
  EXPECT_NE(
      wmfc::scoring_identity(bands, {"latent_pred_error"}, wmfc::InferencePrecision::kBFloat16),
      identity_of(dir, "{\"bands\": 1}", {"latent_pred_error"}));
  EXPECT_NE(wmfc::ScoreCache(dir.path / "scores", recalibrated).file_for(video),
            cache.file_for(video));
}

TEST(ScoreCache, ACorruptFileIsScoredAgainAndRewritten) {
  TempDir dir;
  const std::string identity = identity_of(dir, "{\"bands\": 1}", {"latent_pred_error"});
  wmfc::ScoreCache cache(dir.path / "scores", identity);
  const wmfc::ManifestEntry video = scored_video("v1");
  const wmfc::LatentKey key = video_key("1111111111111111");
  cache.write(video, key, both_models_scores());
  const fs::path file = cache.file_for(video);
  const std::string bytes = wmfc::read_text(file);

  const auto damaged = [&](const std::string& content) {
    std::ofstream(file, std::ios::binary | std::ios::trunc) << content;
    return cache.read(video, key);
  };
  EXPECT_FALSE(damaged(bytes.substr(0, bytes.size() - 3)));  // cut short
  std::string flipped = bytes;
  flipped[flipped.size() - 2] ^= 0x40;  // one payload byte
  EXPECT_FALSE(damaged(flipped));
  EXPECT_FALSE(damaged("WMFCLAT\n" + bytes.substr(8)));  // not a score file
  EXPECT_FALSE(damaged(""));
  EXPECT_EQ(cache.hits(), 0);

  cache.write(video, key, both_models_scores());
  EXPECT_EQ(cache.read(video, key), both_models_scores());
}

TEST(ScoreCache, TheIdentityNeedsABandsFile) {
  EXPECT_EQ(wmfc::test::error_of([] {
              wmfc::scoring_identity(wmfc::Bands{}, {"latent_pred_error"},
                                     wmfc::InferencePrecision::kFloat32);
            }),
            "score cache: the bands were not read from a file");
}

}  // namespace

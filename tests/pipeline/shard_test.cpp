#include "pipeline/shard.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/errors.h"
#include "tests/core/test_util.h"

using wmfc::test::error_of;

TEST(Shard, PackedScoresComeBackBitForBit) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<wmfc::PairScores> scores = {
      {{"latent_pred_error", {0.1, 1e-300, -inf, 3.0}}, {"mahalanobis", {}}},
      {},
      {{"frame_stats", {nan, inf, 5e-324}}}};
  const auto back = wmfc::unpack_scores(wmfc::pack_scores(scores));
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[0], scores[0]);
  EXPECT_TRUE(back[1].empty());
  const auto& fs = back[2].at("frame_stats");
  ASSERT_EQ(fs.size(), 3u);
  EXPECT_TRUE(std::isnan(fs[0]));
  EXPECT_EQ(fs[1], inf);
  EXPECT_EQ(fs[2], 5e-324);
}

TEST(Shard, DamagedBytesAreADataError) {
  const std::string bytes = wmfc::pack_scores({{{"latent_std", {1.0, 2.0}}}});
  EXPECT_EQ(error_of([&] { wmfc::unpack_scores(bytes.substr(0, bytes.size() - 1)); }),
            "packed scores: cut short");
  EXPECT_EQ(error_of([&] { wmfc::unpack_scores(bytes + "x"); }),
            "packed scores: bytes after the end");
  std::string huge = bytes;
  huge[7] = '\x7f';  // the map count's top byte
  EXPECT_EQ(error_of([&] { wmfc::unpack_scores(huge); }), "packed scores: damaged count");
}

// In a single process every video is run, and the results come back by index.
TEST(Shard, OneProcessRunsEveryVideoInOrder) {
  std::vector<wmfc::ManifestEntry> entries(5);
  std::vector<const wmfc::ManifestEntry*> videos;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    entries[i].id = "v" + std::to_string(i);
    videos.push_back(&entries[i]);
  }
  wmfc::Progress progress("test", 5, "videos");
  const auto results = wmfc::for_each_video_sharded(
      videos, 2, progress,
      [](std::size_t i, const wmfc::ManifestEntry& v) { return v.id + "@" + std::to_string(i); });
  EXPECT_EQ(results, (std::vector<std::string>{"v0@0", "v1@1", "v2@2", "v3@3", "v4@4"}));
}

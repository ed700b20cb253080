#include "models/data_options.h"

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/errors.h"
#include "tests/core/test_util.h"

using wmfc::test::error_of;

TEST(DataOptions, ReadsDataAndCacheSections) {
  auto config = wmfc::Config::parse(
      "data:\n  manifest: /d/manifest.yaml\n  resolution: [512, 288]\n  skip: 2\n  trim_frames: "
      "40\n"
      "cache:\n  dir: /c\n  fp16: true\n",
      "e.yaml");
  const auto data = wmfc::data_options_from(config.root().child("data"));
  EXPECT_EQ(data.manifest, "/d/manifest.yaml");
  const auto read = data.read_options();
  EXPECT_EQ(read.width, 512);
  EXPECT_EQ(read.height, 288);
  EXPECT_EQ(read.skip, 2);
  EXPECT_EQ(read.max_frames, 40);
  const auto cache = wmfc::cache_options_from(config.root().child("cache"));
  EXPECT_EQ(cache.dir, "/c");
  EXPECT_TRUE(cache.fp16);
  EXPECT_EQ(cache.batch_size, 32);
  EXPECT_NO_THROW(config.root().reject_unknown());
}

TEST(DataOptions, ResolutionMustBeMultiplesOf16AndManifestIsRequired) {
  auto bad = wmfc::Config::parse("data:\n  manifest: m.yaml\n  resolution: [250, 144]\n", "e.yaml");
  EXPECT_EQ(error_of([&] { wmfc::data_options_from(bad.root().child("data")); }),
            "e.yaml:3: data.resolution: width and height must be multiples of 16 in [16, 8192] "
            "(the tokenizer's stride), got [250, 144]");
  auto none = wmfc::Config::parse("data:\n  skip: 1\n", "e.yaml");
  EXPECT_THROW(wmfc::data_options_from(none.root().child("data")), wmfc::ConfigError);
}

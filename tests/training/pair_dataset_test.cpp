#include "training/pair_dataset.h"

#include <gtest/gtest.h>

#include "core/errors.h"
#include "models/world_model.h"
#include "tests/core/test_util.h"

using wmfc::test::error_of;

namespace {

wmfc::VideoSample video(const std::string& id, std::int64_t frames, float offset) {
  wmfc::VideoSample v;
  v.id = id;
  // Latent of frame t is filled with offset + t: every pair is identifiable.
  v.latents = (torch::arange(frames).to(torch::kFloat32) + offset)
                  .view({frames, 1, 1, 1})
                  .expand({frames, 2, 3, 4})
                  .contiguous();
  v.frames = torch::full({frames, 3, 16, 16}, 255, torch::kUInt8);
  return v;
}

wmfc::Manifest manifest_with(int train_success, int val_success) {
  wmfc::Manifest m;
  m.file = "/data/manifest.yaml";
  for (int i = 0; i < train_success; ++i) {
    wmfc::ManifestEntry e;
    e.id = "t" + std::to_string(i);
    m.videos.push_back(e);
  }
  for (int i = 0; i < val_success; ++i) {
    wmfc::ManifestEntry e;
    e.id = "v" + std::to_string(i);
    e.split = wmfc::Split::kVal;
    m.videos.push_back(e);
  }
  return m;
}

}  // namespace

TEST(PairDataset, PairsAreConsecutiveFramesOfOneVideo) {
  wmfc::PairDataset dataset;
  dataset.add(video("a", 4, 0));
  dataset.add(video("b", 3, 100));
  ASSERT_EQ(dataset.size(), 3 + 2);
  const auto batch = dataset.collate({0, 4});
  EXPECT_EQ(batch.size, 2);
  EXPECT_EQ(batch.at("z_t").sizes(), (std::vector<std::int64_t>{2, 2, 3, 4}));
  EXPECT_EQ(batch.at("z_t")[0][0][0][0].item<float>(), 0.0f);
  EXPECT_EQ(batch.at("z_next")[0][0][0][0].item<float>(), 1.0f);
  EXPECT_EQ(batch.at("z_t")[1][0][0][0].item<float>(), 101.0f);
  EXPECT_EQ(batch.at("z_next")[1][0][0][0].item<float>(), 102.0f);
  EXPECT_EQ(batch.at("x_next").sizes(), (std::vector<std::int64_t>{2, 3, 16, 16}));
  EXPECT_FLOAT_EQ(batch.at("x_next").max().item<float>(), 1.0f);
}

TEST(PairDataset, HistoryStacksOldestFirstFromTheFirstPair) {
  wmfc::PairDataset dataset(3);
  dataset.add(video("a", 5, 0));
  // Every pair t = 0 … 3 whatever k, as the scorer scores them: before the video, z_0 repeats.
  ASSERT_EQ(dataset.size(), 4);
  const auto batch = dataset.collate({0, 1, 3});
  EXPECT_EQ(batch.at("z_t").sizes(), (std::vector<std::int64_t>{3, 3, 2, 3, 4}));
  const auto first = [&](std::int64_t b, std::int64_t step) {
    return batch.at("z_t")[b][step][0][0][0].item<float>();
  };
  EXPECT_EQ(std::vector<float>({first(0, 0), first(0, 1), first(0, 2)}),
            std::vector<float>({0, 0, 0}));
  EXPECT_EQ(std::vector<float>({first(1, 0), first(1, 1), first(1, 2)}),
            std::vector<float>({0, 0, 1}));
  EXPECT_EQ(std::vector<float>({first(2, 0), first(2, 1), first(2, 2)}),
            std::vector<float>({1, 2, 3}));
  EXPECT_EQ(batch.at("z_next")[2][0][0][0].item<float>(), 4.0f);
  // The scorer's input of the same pair is the same tensor.
  EXPECT_TRUE(
      torch::equal(batch.at("z_t")[1], wmfc::history_window(video("a", 5, 0).latents, 1, 3)));
  EXPECT_EQ(dataset.collate({0}, /*with_frames=*/false).tensors.count("x_next"), 0u);
}

TEST(PairDataset, TooShortOrMismatchedVideoIsDataError) {
  wmfc::PairDataset dataset(2);
  EXPECT_EQ(error_of([&] { dataset.add(video("short", 1, 0)); }),
            "short: 1 kept frame(s), a pair needs at least 2 (data.skip, data.trim_frames)");
  auto bad = video("bad", 5, 0);
  bad.frames = bad.frames.slice(0, 0, 4);
  EXPECT_EQ(error_of([&] { dataset.add(bad); }),
            "bad: 4 frames but 5 latents (stale latent cache?)");
}

TEST(PairDataset, PairsFromTheOnsetStartAtTheFirstLaterFrameAtOrAfterIt) {
  // 10 fps: onset 2.5 s is source frame 25, the later frame of pair 24 (skip 1) or of pair 4
  // (skip 5, kept frame 5); before the first frame, pair 0; beyond the kept frames, the last pair.
  EXPECT_EQ(wmfc::first_pair_at_onset(2.5, 10, 1, 100), 24);
  EXPECT_EQ(wmfc::first_pair_at_onset(2.5, 10, 5, 20), 4);
  EXPECT_EQ(wmfc::first_pair_at_onset(2.51, 10, 5, 20), 5);
  EXPECT_EQ(wmfc::first_pair_at_onset(0.0, 10, 1, 100), 0);
  EXPECT_EQ(wmfc::first_pair_at_onset(30.0, 10, 1, 100), 98);
  wmfc::PairDataset dataset;
  auto late = video("late", 6, 0);
  late.first_pair = 3;
  dataset.add(late);
  ASSERT_EQ(dataset.size(), 2);  // pairs 3 and 4
  EXPECT_EQ(dataset.collate({0}).at("z_t")[0][0][0][0].item<float>(), 3.0f);
  auto beyond = video("beyond", 6, 0);
  beyond.first_pair = 5;
  EXPECT_EQ(error_of([&] { dataset.add(beyond); }),
            "beyond: first pair 5 outside the video's pairs 0 … 4");
}

TEST(SplitVideos, UsesValSplitWhenPresent) {
  const auto m = manifest_with(3, 2);
  const auto split = wmfc::split_videos(m, wmfc::VideoClass::kSuccess, 0.3, 1);
  EXPECT_EQ(split.train.size(), 3u);
  EXPECT_EQ(split.val.size(), 2u);
}

TEST(SplitVideos, HoldsOutAFractionByVideoDeterministically) {
  const auto m = manifest_with(10, 0);
  const auto a = wmfc::split_videos(m, wmfc::VideoClass::kSuccess, 0.3, 5);
  const auto b = wmfc::split_videos(m, wmfc::VideoClass::kSuccess, 0.3, 5);
  EXPECT_EQ(a.train.size(), 7u);
  EXPECT_EQ(a.val.size(), 3u);
  EXPECT_EQ(a.val, b.val);
  for (const auto* v : a.val)
    EXPECT_EQ(std::count(a.train.begin(), a.train.end(), v), 0);
}

TEST(SplitVideos, EmptyClassIsDataError) {
  const auto m = manifest_with(2, 0);
  EXPECT_EQ(error_of([&] { wmfc::split_videos(m, wmfc::VideoClass::kFailure, 0.3, 1); }),
            "no train-split failure videos in /data/manifest.yaml");
  const auto one = manifest_with(1, 0);
  EXPECT_EQ(error_of([&] { wmfc::split_videos(one, wmfc::VideoClass::kSuccess, 0.3, 1); }),
            "one train-split video and no val split for success videos in /data/manifest.yaml: at "
            "least two are needed to hold one out for validation");
}

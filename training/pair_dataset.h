// Frame pairs (z_t, z_{t+1}) with their frames (x_t, x_{t+1}) at model resolution, over a set of
// videos held in memory: latents as float32 from the latent cache, frames as uint8. A video of T
// kept frames (data.skip, data.trim_frames) gives the T−1 pairs t = 0 … T−2 whatever the history
// k; the input of pair t is history_window(latents, t, k) (models/world_model.h), the same input
// the scorer and the live monitor build.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/manifest.h"
#include "models/data_options.h"
#include "training/task.h"

namespace wmfc {

class LatentCache;

struct VideoSample {
  std::string id;
  torch::Tensor latents;        // [T,C,h,w] float32
  torch::Tensor frames;         // [T,3,H,W] uint8 RGB; undefined when the dataset needs no frames
  std::int64_t first_pair = 0;  // the video's pairs are first_pair … T−2 (at most T−2)
};

class PairDataset {
 public:
  // `history` = k latents per input (k = 1: the paper).
  explicit PairDataset(std::int64_t history = 1);

  void add(VideoSample video);
  std::int64_t size() const { return static_cast<std::int64_t>(pairs_.size()); }
  std::int64_t videos() const { return static_cast<std::int64_t>(videos_.size()); }

  std::int64_t history() const { return history_; }
  bool has_frames() const { return !videos_.empty() && videos_.front().frames.defined(); }

  // Batch tensors: "z_t" [B,C,h,w] (k = 1) or [B,k,C,h,w] (oldest first); "z_next" [B,C,h,w];
  // when the videos have frames and `with_frames`, also "x_t", "x_next" [B,3,H,W] float in [-1,1].
  Batch collate(const std::vector<std::int64_t>& indices, bool with_frames = true) const;

 private:
  std::int64_t history_;
  std::vector<VideoSample> videos_;
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs_;  // (video, t)
};

// Which pairs of a video a dataset holds.
enum class PairsFrom {
  kStart,  // every pair
  kOnset,  // the pairs whose later frame is at or after the video's onset_s (when an observer
           // can tell its class), at least the last pair
};

// The first pair t whose later frame, source frame (t+1)·skip, comes at or after onset_s:
// t = ⌈onset_s·fps/skip⌉ − 1, within [0, kept_frames − 2].
std::int64_t first_pair_at_onset(double onset_s, double fps, std::int64_t skip,
                                 std::int64_t kept_frames);

// Reads `entries` into a dataset: latents from `cache` (encoding what is missing), frames decoded
// at the model resolution when `with_frames`. DataError when a video's frame and latent counts
// disagree or a video has fewer than 2 frames.
PairDataset load_pair_dataset(const std::vector<const ManifestEntry*>& entries, LatentCache& cache,
                              const DataOptions& data, std::int64_t history, bool with_frames,
                              PairsFrom from = PairsFrom::kStart);

// Splits the train videos of one class into train/val by video: the manifest's val split when it
// has one for that class, else a seeded `val_fraction` of the train videos (at least one each).
struct VideoSplit {
  std::vector<const ManifestEntry*> train;
  std::vector<const ManifestEntry*> val;
};
VideoSplit split_videos(const Manifest& manifest, VideoClass video_class, double val_fraction,
                        std::uint64_t seed);

}  // namespace wmfc

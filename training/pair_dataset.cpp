#include "training/pair_dataset.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/errors.h"
#include "core/tensor.h"
#include "core/video.h"
#include "models/latent_cache.h"
#include "models/world_model.h"

namespace wmfc {

PairDataset::PairDataset(std::int64_t history) : history_(history) {
  if (history < 1)
    throw ConfigError("world_model.history: must be >= 1, got " + std::to_string(history));
}

void PairDataset::add(VideoSample video) {
  const std::int64_t frames = video.latents.size(0);
  if (video.frames.defined() && video.frames.size(0) != frames) {
    throw DataError(video.id + ": " + std::to_string(video.frames.size(0)) + " frames but " +
                    std::to_string(frames) + " latents (stale latent cache?)");
  }
  if (frames < 2) {
    throw DataError(video.id + ": " + std::to_string(frames) +
                    " kept frame(s), a pair needs at least 2 (data.skip, data.trim_frames)");
  }
  if (video.first_pair < 0 || video.first_pair > frames - 2) {
    throw DataError(video.id + ": first pair " + std::to_string(video.first_pair) +
                    " outside the video's pairs 0 … " + std::to_string(frames - 2));
  }
  const auto index = static_cast<std::int32_t>(videos_.size());
  for (std::int64_t t = video.first_pair; t + 1 < frames; ++t) {
    pairs_.emplace_back(index, static_cast<std::int32_t>(t));
  }
  videos_.push_back(std::move(video));
}

Batch PairDataset::collate(const std::vector<std::int64_t>& indices, bool with_frames) const {
  std::vector<torch::Tensor> z_t, z_next, x_t, x_next;
  with_frames = with_frames && has_frames();
  for (const auto i : indices) {
    const auto [v, t] = pairs_.at(static_cast<std::size_t>(i));
    const VideoSample& video = videos_[static_cast<std::size_t>(v)];
    z_t.push_back(history_window(video.latents, t, history_));
    z_next.push_back(video.latents[t + 1]);
    if (with_frames) {
      x_t.push_back(video.frames[t]);
      x_next.push_back(video.frames[t + 1]);
    }
  }
  Batch batch;
  batch.size = static_cast<std::int64_t>(indices.size());
  batch.tensors["z_t"] = torch::stack(z_t);
  batch.tensors["z_next"] = torch::stack(z_next);
  if (with_frames) {
    batch.tensors["x_t"] = bytes_to_unit(torch::stack(x_t));
    batch.tensors["x_next"] = bytes_to_unit(torch::stack(x_next));
  }
  return batch;
}

std::int64_t first_pair_at_onset(double onset_s, double fps, std::int64_t skip,
                                 std::int64_t kept_frames) {
  const double later_frame = std::ceil(onset_s * fps / static_cast<double>(skip) - 1e-9);
  const auto t = static_cast<std::int64_t>(later_frame) - 1;
  return std::clamp<std::int64_t>(t, 0, std::max<std::int64_t>(0, kept_frames - 2));
}

PairDataset load_pair_dataset(const std::vector<const ManifestEntry*>& entries, LatentCache& cache,
                              const DataOptions& data, std::int64_t history, bool with_frames,
                              PairsFrom from) {
  cache.ensure(entries);
  PairDataset dataset(history);
  for (const ManifestEntry* entry : entries) {
    VideoSample sample;
    sample.id = entry->id;
    sample.latents = cache.latents(*entry);
    if (from == PairsFrom::kOnset) {
      sample.first_pair =
          first_pair_at_onset(entry->onset_s, entry->fps, data.skip, sample.latents.size(0));
    }
    if (with_frames) {
      VideoReadOptions read = data.read_options();
      read.fps = entry->fps;
      read.topic = entry->topic;
      sample.frames = frames_to_bytes(read_video(entry->path, read).frames);
    }
    dataset.add(std::move(sample));
  }
  return dataset;
}

VideoSplit split_videos(const Manifest& manifest, VideoClass video_class, double val_fraction,
                        std::uint64_t seed) {
  VideoSplit split;
  split.train = manifest.select(Split::kTrain, video_class);
  split.val = manifest.select(Split::kVal, video_class);
  const std::string what =
      std::string(to_string(video_class)) + " videos in " + manifest.file.string();
  if (split.train.empty()) throw DataError("no train-split " + what);
  if (!split.val.empty()) return split;
  if (split.train.size() < 2) {
    throw DataError("one train-split video and no val split for " + what +
                    ": at least two are needed to hold one out for validation");
  }
  std::vector<const ManifestEntry*> shuffled = split.train;
  std::mt19937_64 engine(seed);
  std::shuffle(shuffled.begin(), shuffled.end(), engine);
  auto n_val =
      static_cast<std::size_t>(std::lround(val_fraction * static_cast<double>(shuffled.size())));
  n_val = std::clamp<std::size_t>(n_val, 1, shuffled.size() - 1);
  split.val.assign(shuffled.begin(), shuffled.begin() + static_cast<long>(n_val));
  split.train.assign(shuffled.begin() + static_cast<long>(n_val), shuffled.end());
  return split;
}

}  // namespace wmfc

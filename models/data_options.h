// The `data` and `cache` config sections, shared by every stage that reads videos or latents:
//
//   data:
//     manifest: ../data/synth/manifest.yaml  # data-set index (core/manifest.h)
//     resolution: [256, 144]                 # model resolution [width, height], multiples of 16
//     skip: 1                                # keep every skip-th frame
//     trim_frames: 0                         # keep at most this many frames per video (0 = all)
//   cache:
//     dir: cache/latents                     # latent cache folder (models/latent_cache.h)
//     fp16: false                            # store latents as float16 (half the disk)
//     batch_size: 32                         # frames per tokenizer call when encoding
#pragma once

#include <cstdint>
#include <filesystem>

#include "core/video.h"

namespace wmfc {

class Section;

struct DataOptions {
  std::filesystem::path manifest;
  int width = 256;
  int height = 144;
  int skip = 1;
  int trim_frames = 0;

  // How frames are read for the models: resized to width x height, skipped, trimmed.
  VideoReadOptions read_options() const;
};

// Reads the `data` section. `manifest` is required; resolution must be multiples of 16.
DataOptions data_options_from(const Section& section);

struct CacheOptions {
  std::filesystem::path dir = "cache/latents";
  bool fp16 = false;
  std::int64_t batch_size = 32;
};

CacheOptions cache_options_from(const Section& section);

}  // namespace wmfc

#include "models/data_options.h"

#include "core/config.h"
#include "models/tokenizer.h"

namespace wmfc {

VideoReadOptions DataOptions::read_options() const {
  VideoReadOptions r;
  r.width = width;
  r.height = height;
  r.skip = skip;
  r.max_frames = trim_frames;
  return r;
}

DataOptions data_options_from(const Section& s) {
  DataOptions o;
  o.manifest = s.path("manifest", "");
  if (o.manifest.empty())
    s.fail("manifest", "is required: the path of the data set's manifest.yaml");
  const auto resolution = s.integers("resolution", {o.width, o.height});
  if (resolution.size() != 2) {
    s.fail("resolution",
           "must be [width, height], got " + std::to_string(resolution.size()) + " values");
  }
  for (auto v : resolution) {
    if (v < kTokenizerStride || v > 8192 || v % kTokenizerStride != 0) {
      s.fail("resolution",
             "width and height must be multiples of 16 in [16, 8192] (the "
             "tokenizer's stride), got [" +
                 std::to_string(resolution[0]) + ", " + std::to_string(resolution[1]) + "]");
    }
  }
  o.width = static_cast<int>(resolution[0]);
  o.height = static_cast<int>(resolution[1]);
  o.skip = static_cast<int>(s.int_in_range("skip", o.skip, 1, 1000));
  o.trim_frames = static_cast<int>(s.int_in_range("trim_frames", o.trim_frames, 0, 1000000));
  return o;
}

CacheOptions cache_options_from(const Section& s) {
  CacheOptions o;
  o.dir = s.path("dir", o.dir.string());
  o.fp16 = s.boolean("fp16", o.fp16);
  o.batch_size = s.int_in_range("batch_size", o.batch_size, 1, 4096);
  return o;
}

}  // namespace wmfc

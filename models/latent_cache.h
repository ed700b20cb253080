// On-disk cache of tokenizer latents, one file per video (docs/models.md, "Latent cache").
//
// An entry is keyed by (tokenizer content hash, video content hash, image topic of a recording,
// resolution, skip, trim, storage dtype). The key decides the folder,
//   <dir>/<tokenizer hash>/<W>x<H>-skip<S>-trim<N>-<f32|f16>/<video id>.latent
// and is repeated in the file's header together with the shape, the payload size and a payload
// hash. On every read the header is checked against the key the caller expects: an entry whose
// video changed (stale) or whose bytes do not add up (corrupt: bad magic/header, wrong size or
// payload hash) is re-encoded and rewritten, never used. Writes are atomic.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/manifest.h"
#include "core/video.h"
#include "models/data_options.h"
#include "models/tokenizer.h"

namespace wmfc {

constexpr int kLatentCacheFormatVersion = 1;

struct LatentKey {
  std::string tokenizer_hash;
  std::string video_hash;  // hash_file of the video (file or frame folder)
  std::string topic;       // the image topic read from a recording (.bag, .mcap); else empty
  int width = 0;
  int height = 0;
  int skip = 1;
  int trim_frames = 0;
  bool fp16 = false;

  bool operator==(const LatentKey& other) const;
  bool operator!=(const LatentKey& other) const { return !(*this == other); }
};

// The key as canonical JSON text, as the file headers record it (the score cache keys on it too).
std::string key_text(const LatentKey& key);
// A video id as a file name: letters, digits, '.', '-' and '_' stay, anything else becomes '_'
// (the file headers' video id and hash tell colliding ids apart).
std::string cache_file_stem(const std::string& video_id);

enum class CacheStatus { kHit, kMissing, kStale, kCorrupt };
const char* to_string(CacheStatus status);

struct CacheStats {
  std::int64_t hits = 0;
  std::int64_t misses = 0;   // no file yet
  std::int64_t rebuilt = 0;  // stale or corrupt files re-encoded
  std::int64_t frames_encoded = 0;
  double encode_seconds = 0.0;  // decoding the videos + running the tokenizer + writing
};

class LatentCache {
 public:
  // `read` gives the model resolution, skip and trim (DataOptions::read_options()); its width
  // and height must be multiples of 16.
  LatentCache(CacheOptions options, std::shared_ptr<Tokenizer> tokenizer, VideoReadOptions read);

  // Latents [T,C,H/16,W/16] float32 on the CPU of one video; encoded and stored first when the
  // entry is missing, stale or corrupt. Thread-safe (one entry is encoded at a time). DataError
  // naming the video when the tokenizer gives NaN or Inf (nothing is stored then).
  // `decoded` (optional): when the entry had to be encoded, receives the frames decoded for it
  // (the kept frames, at the model resolution, BGR) so that a caller that needs the pixels too
  // does not decode the video a second time; left empty on a cache hit.
  torch::Tensor latents(const ManifestEntry& entry, std::vector<cv::Mat>* decoded = nullptr);
  // Makes sure every entry is cached, encoding the missing ones with a progress bar; returns the
  // counts of this call.
  CacheStats ensure(const std::vector<const ManifestEntry*>& entries);

  // What a read of `entry` would find, without encoding anything.
  CacheStatus status(const ManifestEntry& entry);
  // The key and file of `entry` (hashes the video once per process while it is unchanged).
  LatentKey key_for(const ManifestEntry& entry);
  std::filesystem::path file_for(const ManifestEntry& entry, const LatentKey& key) const;

  // Totals since construction.
  CacheStats stats() const;
  const Tokenizer& tokenizer() const { return *tokenizer_; }

 private:
  struct VideoHash {
    std::uintmax_t size = 0;
    std::filesystem::file_time_type modified;
    std::string hash;
  };
  torch::Tensor latents_locked(const ManifestEntry& entry, CacheStats& stats,
                               std::vector<cv::Mat>* decoded = nullptr);
  torch::Tensor encode_video(const ManifestEntry& entry, std::vector<cv::Mat>* decoded);

  CacheOptions options_;
  std::shared_ptr<Tokenizer> tokenizer_;
  VideoReadOptions read_;
  std::map<std::string, VideoHash> video_hashes_;
  CacheStats totals_;
  mutable std::mutex mutex_;
};

// ---- the file format, exposed for tests and tools --------------------------------------------
struct LatentFile {
  LatentKey key;
  std::string video_id;
  torch::Tensor latents;  // [T,C,h,w] float32
};
// Writes atomically: magic "WMFCLAT\n", uint32 header length, JSON header, raw payload.
void write_latent_file(const std::filesystem::path& file, const LatentFile& content);
// Reads and verifies a file. `status` is kHit on success, kCorrupt when it does not parse, its
// size/hash do not add up or a value is NaN or Inf (the returned tensor is then undefined,
// `problem` says why; the cache re-encodes such an entry with a warning naming it), kMissing
// when there is no file. DataError when it was written by a newer format version.
LatentFile read_latent_file(const std::filesystem::path& file, CacheStatus* status,
                            std::string* problem = nullptr);

}  // namespace wmfc

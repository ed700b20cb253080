// On-disk cache of the per-pair scores `wmfc eval` computes (eval.score_cache, docs/calibration.md
// "The score cache"): one file per test video, holding both world models' scores of every
// evaluated metric, so that a second eval of the same videos with the same detector (another
// quantile, eval.detector, combination or a superset manifest) decides without scoring again.
//
// An entry is valid for exactly one scoring identity and one video:
//   identity   the bands file's content hash (it names the config, tokenizer, both models and the
//              statistics), the evaluated metrics and the arithmetic of the decoder
//   video      the video's latent key (models/latent_cache.h: tokenizer, video content hash,
//              resolution, skip, trim)
// The identity decides the folder, <dir>/<identity hash>/<video id>.scores; the file's header
// repeats both, with the video id, and is checked on every read. A file of another identity or
// video (stale) or whose bytes do not add up (corrupt) is scored again and rewritten, never used.
// Writes are atomic. The scoring code itself is not part of the key: after a wmfc update that
// changes how a score is computed, clear the folder.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibration/bands.h"
#include "core/manifest.h"
#include "models/latent_cache.h"
#include "models/tokenizer.h"

namespace wmfc {

constexpr int kScoreCacheFormatVersion = 1;

// The scoring identity of an eval (see above), as canonical JSON text.
std::string scoring_identity(const Bands& bands, const std::vector<std::string>& metrics,
                             InferencePrecision precision);

class ScoreCache {
 public:
  ScoreCache(const std::filesystem::path& dir, std::string identity);

  // The packed scores (pipeline/shard.h pack_scores) stored for `entry` under this identity and
  // `key`; nullopt when there is none, it is stale, or it is corrupt (a warning names the file).
  // Thread-safe.
  std::optional<std::string> read(const ManifestEntry& entry, const LatentKey& key);
  // Stores `packed` for `entry` (atomically). Thread-safe.
  void write(const ManifestEntry& entry, const LatentKey& key, const std::string& packed);

  const std::filesystem::path& folder() const { return folder_; }
  std::filesystem::path file_for(const ManifestEntry& entry) const;
  std::int64_t hits() const { return hits_.load(); }

 private:
  std::string header_for(const ManifestEntry& entry, const LatentKey& key) const;

  std::string identity_;
  std::filesystem::path folder_;
  std::atomic<std::int64_t> hits_{0};
};

}  // namespace wmfc

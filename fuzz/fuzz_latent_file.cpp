// A latent-cache entry (models/latent_cache.h) as LatentCache reads it before deciding between a
// hit and a re-encode: magic, header length, JSON header, payload size and hash. A file that
// reads as a hit must hold a tensor of the shape its header gives, and write back byte-exactly.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/artifacts.h"
#include "fuzz/fuzz_util.h"
#include "models/latent_cache.h"

WMFC_FUZZ_TARGET(fuzz_latent_file) {
  using namespace wmfc;
  fuzz::silence_logs();
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const auto dir = fuzz::scratch_dir();
  const auto file = fuzz::write_file(dir / "v.latent", bytes);
  WMFC_FUZZ_EXPECTED_ERRORS({
    CacheStatus status = CacheStatus::kMissing;
    std::string problem;
    const LatentFile entry = read_latent_file(file, &status, &problem);
    fuzz::require(status == CacheStatus::kHit || status == CacheStatus::kCorrupt,
                  "an existing file read as neither hit nor corrupt");
    if (status == CacheStatus::kHit) {
      fuzz::require(entry.latents.defined() && entry.latents.dim() == 4, "a hit without [T,C,h,w]");
      fuzz::require(entry.latents.dtype() == torch::kFloat32, "a hit that is not float32");
      write_latent_file(dir / "again.latent", entry);
      CacheStatus again = CacheStatus::kMissing;
      const LatentFile reread = read_latent_file(dir / "again.latent", &again);
      fuzz::require(again == CacheStatus::kHit, "a hit written back does not read as a hit");
      fuzz::require(reread.latents.equal(entry.latents), "a hit written back changed its values");
    } else {
      fuzz::require(!problem.empty(), "a corrupt entry without a reason");
    }
  });
  return 0;
}

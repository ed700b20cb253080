// bands.json (calibration/bands.h) as `wmfc eval`, `monitor` and `serve` read it: provenance,
// quantiles, per model × metric the sorted calibration scores and thresholds, and the references
// to statistics siblings with their hashes.
#include <cstddef>
#include <cstdint>

#include "calibration/bands.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_bands) {
  using namespace wmfc;
  fuzz::silence_logs();
  const auto file = fuzz::write_file(fuzz::scratch_dir() / "bands.json",
                                     std::string_view(reinterpret_cast<const char*>(data), size));
  WMFC_FUZZ_EXPECTED_ERRORS({
    const Bands bands = read_bands(file);
    // Every band that loads answers what eval, monitor and serve ask of it.
    for (const ModelBands* m : {&bands.success, &bands.failure}) {
      for (const auto& [metric, band] : m->metrics) {
        (void)metric;
        // Video ids are optional ("videos" is written when known); listed, one per score.
        fuzz::require(band.videos.empty() || band.videos.size() == band.scores.size(),
                      "scores without their videos");
        fuzz::require(band.minima_videos.empty() || band.minima_videos.size() == band.minima.size(),
                      "minima without their videos");
        for (const double q : bands.quantiles) {
          (void)band.threshold(q);
          (void)band.lower_threshold(q);
        }
        if (!band.scores.empty()) (void)band.p_value(band.scores.back(), band.scores.front());
        // A per-pair band (band_reference: pair) answers at every pair, before its trajectories
        // start and past their end.
        for (const std::int64_t t : {std::int64_t{0}, std::int64_t{1}, std::int64_t{1} << 40}) {
          for (const double q : bands.quantiles) {
            (void)band.threshold_at(t, q, band.method);
            (void)band.lower_threshold_at(t, q, QuantileMethod::kConformal);
          }
          if (!band.scores.empty())
            (void)band.p_value_at(t, band.scores.back(), band.scores.front());
        }
      }
    }
  });
  return 0;
}

// The per-frame ground-truth CSV of a synthetic video (simulator/dataset.h,
// truth/<id>.csv), as the readability checks and the analysis scripts' C++ side read it.
#include <cstddef>
#include <cstdint>

#include "simulator/dataset.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_truth_csv) {
  using namespace wmfc;
  fuzz::silence_logs();
  const auto file = fuzz::write_file(fuzz::scratch_dir() / "truth.csv",
                                     std::string_view(reinterpret_cast<const char*>(data), size));
  WMFC_FUZZ_EXPECTED_ERRORS({
    const auto frames = synth::read_truth_csv(file);
    for (std::size_t i = 1; i < frames.size(); ++i)
      (void)frames[i].t;
  });
  return 0;
}

// The data-set manifest (core/manifest.h) as `wmfc manifest check`, `train`, `encode` and
// `calibrate` read it, then written back and read again (the round trip must keep every entry).
// The scratch folder holds videos/a.mp4, videos/b.avi and a frame folder frames/c so that paths
// the fuzzer finds resolve.
#include <cstddef>
#include <cstdint>

#include "core/manifest.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_manifest) {
  using namespace wmfc;
  fuzz::silence_logs();
  const auto dir = fuzz::scratch_dir();
  static const bool files = [&] {
    fuzz::write_file(dir / "videos/a.mp4", "not decoded unless probed");
    fuzz::write_file(dir / "videos/b.avi", "");
    fuzz::write_file(dir / "frames/c/000000.png", "");
    return true;
  }();
  (void)files;
  const auto file = fuzz::write_file(dir / "manifest.yaml",
                                     std::string_view(reinterpret_cast<const char*>(data), size));
  WMFC_FUZZ_EXPECTED_ERRORS({
    const Manifest m = load_manifest(file);
    save_manifest(m, dir / "again.yaml");
    const Manifest again = load_manifest(dir / "again.yaml");
    fuzz::require(again.videos.size() == m.videos.size(), "manifest round trip lost entries");
    for (std::size_t i = 0; i < m.videos.size(); ++i) {
      fuzz::require(again.videos[i].id == m.videos[i].id, "manifest round trip changed an id");
      fuzz::require(again.videos[i].path == m.videos[i].path, "manifest round trip moved a path");
    }
  });
  return 0;
}

// The data-set index (DESIGN §5): one entry per video with its class, split and onset time.
//
//   format_version: 1
//   videos:
//     - {id: s000, path: videos/s000.mp4, class: success, split: train, fps: 10, onset_s: 4.2,
//        scenario: success, severity: 0.31}
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace wmfc {

enum class VideoClass { kSuccess, kFailure, kOod };
enum class Split { kTrain, kVal, kCalib, kTest };

const char* to_string(VideoClass c);
const char* to_string(Split s);
// Parse "success|failure|ood" / "train|val|calib|test"; nullopt when unknown.
std::optional<VideoClass> parse_video_class(const std::string& text);
std::optional<Split> parse_split(const std::string& text);

struct ManifestEntry {
  std::string id;
  std::filesystem::path path;  // absolute (resolved against the manifest's folder)
  std::string relative_path;   // as written in the manifest
  VideoClass video_class = VideoClass::kSuccess;
  Split split = Split::kTrain;
  double fps = 0.0;
  double onset_s = 0.0;    // when a human observer can tell the class
  std::string scenario;    // optional: e.g. "occlusion", "glare"
  double severity = -1.0;  // optional, in [0,1]; -1 when absent
};

struct Manifest {
  std::filesystem::path file;
  std::vector<ManifestEntry> videos;

  // Entries of one split (and optionally one class), in manifest order.
  std::vector<const ManifestEntry*> select(Split split) const;
  std::vector<const ManifestEntry*> select(Split split, VideoClass video_class) const;
  // "split × class" count table, for `wmfc manifest check` and logs.
  std::string counts_table() const;
};

constexpr int kManifestFormatVersion = 1;

// Loads and validates: unique ids, known class and split, fps > 0, files exist. With
// `probe_videos`, also opens every video and checks 0 <= onset_s <= duration.
// Throws DataError naming the manifest, the entry and the problem.
Manifest load_manifest(const std::filesystem::path& file, bool probe_videos = false);

// Writes a manifest atomically (paths as given in `relative_path`).
void save_manifest(const Manifest& manifest, const std::filesystem::path& file);

}  // namespace wmfc

// The data-set index (DESIGN §5): one entry per video with its class, split and onset time.
//
//   format_version: 1
//   regime: site                    # optional: site | new_scenes (below)
//   videos:
//     - {id: s000, path: videos/s000.mp4, class: success, split: train, fps: 10, onset_s: 4.2,
//        scenario: success, severity: 0.31, site: site-20240611, station: st03}
//
// `site` and `station` (optional, both or neither) name the place a video films. The optional
// top-level `regime` declares how the splits share places, and load_manifest refuses a manifest
// whose splits contradict it: `site`, one site inspected again and again (the paper's data):
// every video names its site and station, all the same site, and every station with val, calib
// or test videos has train videos; `new_scenes`, every place unseen elsewhere (the unseen-site
// set): every video names its station, and no station has videos in two splits.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace wmfc {

enum class VideoClass { kSuccess, kFailure, kOod };
enum class Split { kTrain, kVal, kCalib, kTest };
// How the splits share places; kUndeclared: no `regime:` key (nothing is checked).
enum class Regime { kUndeclared, kSite, kNewScenes };

const char* to_string(VideoClass c);
const char* to_string(Split s);
const char* to_string(Regime r);  // "", "site", "new_scenes"
// Parse "success|failure|ood" / "train|val|calib|test" / "site|new_scenes"; nullopt when unknown.
std::optional<VideoClass> parse_video_class(const std::string& text);
std::optional<Split> parse_split(const std::string& text);
std::optional<Regime> parse_regime(const std::string& text);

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
  std::string site;        // optional (with station): the facility, e.g. "site-20240611"
  std::string station;     // optional (with site): the place within it, e.g. "st03"
  std::string topic;       // optional: a recording's image topic (empty: its only one)
};

struct Manifest {
  std::filesystem::path file;
  Regime regime = Regime::kUndeclared;
  std::vector<ManifestEntry> videos;

  // Entries of one split (and optionally one class), in manifest order.
  std::vector<const ManifestEntry*> select(Split split) const;
  std::vector<const ManifestEntry*> select(Split split, VideoClass video_class) const;
  // "split × class" count table, for `wmfc manifest check` and logs.
  std::string counts_table() const;
  // Videos per station and split (site/station, train, val, calib, test, total), stations in
  // order of first appearance; one line when no video names a station or every station has a
  // single video ("N stations, one video each").
  std::string stations_table() const;
};

constexpr int kManifestFormatVersion = 1;

// Loads and validates: unique ids, known class and split, fps > 0 (a recording's, .bag or .mcap,
// may be left out: the fps of its topic's time stamps, read here), files exist, site and
// station both or neither, the splits as the declared regime has them (check_regime). With
// `probe_videos`, also opens every video and checks 0 <= onset_s <= duration.
// Throws DataError naming the manifest, the entry and the problem.
Manifest load_manifest(const std::filesystem::path& file, bool probe_videos = false);

// The regime's rules (above) on a manifest's splits; DataError naming the manifest's file, the
// station and the video that contradicts them. Nothing to check for Regime::kUndeclared.
void check_regime(const Manifest& manifest);

// Writes a manifest atomically (paths as given in `relative_path`).
void save_manifest(const Manifest& manifest, const std::filesystem::path& file);

}  // namespace wmfc

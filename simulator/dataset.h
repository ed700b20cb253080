// A whole simulated data set: the list of videos (split, class, scenario, severity, seed),
// rendered in parallel into a temporary folder beside the output, which replaces the output
// only once everything (videos, per-frame ground truth, manifest) has been written.
//
//   DIR/manifest.yaml            the data-set index (core/manifest.h)
//   DIR/videos/<id>.mp4
//   DIR/truth/<id>.csv           per-frame ground truth (FrameTruth), one row per frame
//   DIR/scenes.csv               per video: station, scene (photo or procedural), draws
//                                needed, label redraws, share of the final second read right
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/manifest.h"
#include "simulator/options.h"
#include "simulator/renderer.h"
#include "simulator/site.h"

namespace wmfc::synth {

struct PlannedVideo {
  VideoSpec spec;  // spec.station: the station it inspects (regime site)
  Split split = Split::kTrain;
  VideoClass video_class = VideoClass::kSuccess;
  std::string site, station;  // what the manifest names
};

struct DatasetPlan {
  Regime regime = Regime::kSite;
  // The site of `seed` at the scale's station count: the one the videos inspect (regime site),
  // or the one whose places they avoid (regime new_scenes: its photos are not drawn).
  Site site;
  std::vector<PlannedVideo> videos;  // manifest order
};

// The videos of the selected scale in manifest order: splits train, val, calib, test; within a
// split success, failure, ood. Failure and OOD videos cycle through their scenario lists
// (continuing across splits); severity = u^k; each video draws from its own seed, derived from
// the video seed and its index, so a video does not depend on which thread renders it or when.
//
// Regime site: each video inspects a station of the site (make_site with the scale's
// stations, photos.fraction of them photo-backed). Failure videos go to the stations with the
// fewest so far among those that host the scenario (Station::hosts; wide_angle only procedural
// ones), success and OOD videos to the stations in proportion to their share of the failures,
// so that a station's share of each class is about the same; a seeded order breaks ties, and
// every station has train videos of both trained classes (ConfigError naming
// synth.scales.<scale>.stations when the split cannot give them). Regime new_scenes (as before
// sites existed, seed = mix(video seed, index)): every video a new scene, exactly
// `photos.fraction` of each class photo-backed (never wide_angle), none of them on a photo of
// the site. `photos` is the library (needed when photos.fraction > 0).
DatasetPlan plan_dataset(const SynthOptions& options, const PhotoLibrary* photos);

// Readability of one scenario's videos at the end (readability.h), over the data set.
struct ScenarioReadability {
  int videos = 0;
  int readable = 0;      // read right on at least success_min_share of the final window
  int last_correct = 0;  // the last frame read right
  int label_redraws = 0;
  std::vector<double> errors;  // angle errors (degrees) of every final frame read
};

struct DatasetSummary {
  Regime regime = Regime::kSite;
  std::string site;  // the site inspected (regime site) or avoided (new_scenes)
  int stations = 0;  // the site's stations, photo-backed ones among them
  int photo_stations = 0;
  int videos = 0;
  int photo_backed = 0;
  int photo_fallbacks = 0;  // asked for a photo, no photo fitted the scenario
  int frames = 0;
  double seconds = 0;
  std::map<std::string, int> per_scenario;
  std::map<std::string, ScenarioReadability> readability;  // by scenario, in plan order
};

// The per-scenario readability table (Markdown): videos, share readable at the end, share of
// last frames read right, median angle error, and (with_redraws, for a data set just drawn)
// label redraws.
std::string readability_table(const std::vector<std::string>& scenarios,
                              const std::map<std::string, ScenarioReadability>& by_scenario,
                              bool with_redraws = true);

// Renders the data set into `out` with `threads` workers (0 = all cores). Bad photos or CSV
// are reported before anything is written; `out` must not exist, be empty, or hold an earlier
// synth output (it has manifest.yaml), which is replaced. Writes a contact sheet when
// `contact_sheet` is not empty.
DatasetSummary generate_dataset(const SynthOptions& options, const std::filesystem::path& out,
                                int threads, const std::filesystem::path& contact_sheet = {});

// Reads a `truth/<id>.csv` written by generate_dataset. DataError naming the file and line for a
// wrong header, a field that is not a number, a missing field or frames out of order.
std::vector<FrameTruth> read_truth_csv(const std::filesystem::path& path);

// The gauge reader on the stored videos of a data set (after the video codec, unlike the check
// generate_dataset makes on the rendered frames): per video and per scenario.
struct StoredVideoReadability {
  std::string id;
  std::string scenario;
  VideoClass video_class = VideoClass::kSuccess;
  VideoReadability readability;
};
struct DatasetReadability {
  std::vector<StoredVideoReadability> videos;  // manifest order
  std::map<std::string, ScenarioReadability> by_scenario;
  std::vector<std::string> scenarios;  // in order of first appearance
};
DatasetReadability measure_dataset_readability(const std::filesystem::path& manifest,
                                               const ReadabilityOptions& options, int threads);
// Videos whose reading agrees with their class (label_agrees).
int videos_agreeing(const DatasetReadability& r, const ReadabilityOptions& options);
// One row per video: id,scenario,class,frames,correct,last_correct,agrees (with a header line).
std::string dataset_readability_csv(const DatasetReadability& r, const ReadabilityOptions& options);

// First, middle and last frame of a few videos per scenario (a site's: first one video of
// every station), one row per video with its id, station, scenario, severity, onset and scene,
// for looking at a data set at a glance.
struct SheetVideo {
  std::string id;
  std::string station;  // empty: not named on the sheet
  std::string scenario;
  double severity = 0;
  double onset_s = 0;
  std::string scene;
  std::vector<cv::Mat> frames;  // first, middle, last
};
cv::Mat contact_sheet(const std::vector<SheetVideo>& videos, int tile_width = 240);

}  // namespace wmfc::synth

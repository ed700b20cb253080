// A whole simulated data set: the list of videos (split, class, scenario, severity, seed),
// rendered in parallel into a temporary folder beside the output, which replaces the output
// only once everything (videos, per-frame ground truth, manifest) has been written.
//
//   DIR/manifest.yaml            the data-set index (core/manifest.h)
//   DIR/videos/<id>.mp4
//   DIR/truth/<id>.csv           per-frame ground truth (FrameTruth), one row per frame
//   DIR/scenes.csv               per video: scene (photo or procedural), draws needed
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/manifest.h"
#include "experiments/synth/options.h"
#include "experiments/synth/renderer.h"

namespace wmfc::synth {

struct PlannedVideo {
  VideoSpec spec;
  Split split = Split::kTrain;
  VideoClass video_class = VideoClass::kSuccess;
};

// The videos of the selected scale in manifest order: splits train, val, calib, test; within a
// split success, failure, ood. Failure and OOD videos cycle through their scenario lists
// (continuing across splits); severity = u^k; exactly `photos.fraction` of each class is
// photo-backed (never wide_angle); each video's seed = mix(global seed, index), so a video does
// not depend on which thread renders it or when.
std::vector<PlannedVideo> plan_dataset(const SynthOptions& options);

struct DatasetSummary {
  int videos = 0;
  int photo_backed = 0;
  int photo_fallbacks = 0;  // asked for a photo, no photo fitted the scenario
  int frames = 0;
  double seconds = 0;
  std::map<std::string, int> per_scenario;
};

// Renders the data set into `out` with `threads` workers (0 = all cores). Bad photos or CSV
// are reported before anything is written; `out` must not exist, be empty, or hold an earlier
// synth output (it has manifest.yaml), which is replaced. Writes a contact sheet when
// `contact_sheet` is not empty.
DatasetSummary generate_dataset(const SynthOptions& options, const std::filesystem::path& out,
                                int threads, const std::filesystem::path& contact_sheet = {});

// First, middle and last frame of a few videos per scenario, one row per video with its id,
// scenario, severity and onset, for looking at a data set at a glance.
struct SheetVideo {
  std::string id;
  std::string scenario;
  double severity = 0;
  double onset_s = 0;
  std::string scene;
  std::vector<cv::Mat> frames;  // first, middle, last
};
cv::Mat contact_sheet(const std::vector<SheetVideo>& videos, int tile_width = 240);

}  // namespace wmfc::synth

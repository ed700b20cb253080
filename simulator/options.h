// Typed options of `wmfc synth`, read from the `synth` section of experiments/synth.yaml
// (docs/simulator.md lists every key with its default).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/manifest.h"
#include "simulator/renderer.h"
#include "simulator/scenario.h"

namespace wmfc::synth {

struct SplitCounts {
  int success = 0, failure = 0, ood = 0;
};

// One data-set size: counts per split (train, val, calib, test) and optional overrides.
struct ScaleOptions {
  std::array<SplitCounts, 4> splits;  // indexed by wmfc::Split
  double duration_s = 0;              // 0 = synth.duration_s
  cv::Size frame{0, 0};               // 0 = synth.resolution
  // The site's stations (regime site); 0 = the most the training split allows, so that every
  // station has a training video of both trained classes: min(train success, train failure).
  int stations = 0;
  int total() const;
  int site_stations() const;  // `stations`, or its default
};

struct PhotoOptions {
  std::filesystem::path folder;   // photos (empty = procedural scenes only)
  std::filesystem::path circles;  // CSV with each photo's dial outline (photos.h)
  double fraction = 0.0;          // share of videos backed by a photo (synth.yaml: 0.3)
};

struct SynthOptions {
  std::uint64_t seed = 20240611;  // the site's (and, unless video_seed is set, the videos')
  // Regime::kSite: every video inspects one of the site's stations; Regime::kNewScenes: every
  // video films a new scene (none of the site's places), the unseen-site set.
  Regime regime = Regime::kSite;
  std::int64_t video_seed = -1;  // the videos' draws; -1 = `seed`
  std::string scale = "paper";
  std::map<std::string, ScaleOptions> scales;  // paper, quick, micro (+ any the config adds)
  RenderOptions render;
  std::vector<Scenario> failure_scenarios;  // failure videos cycle through these
  std::vector<Scenario> ood_scenarios;
  double severity_exponent = 2.0;  // severity = u^k, u ~ U(0,1): subtle cases common
  PhotoOptions photos;
  std::string video_extension = ".mp4";
  int contact_sheet_videos = 3;  // per scenario
  // Only these splits' videos are rendered (empty: all): each is the same video as in the whole
  // data set, since every video's draws follow from the seeds and its place in the plan.
  std::vector<Split> splits;

  std::uint64_t videos_seed() const {
    return video_seed >= 0 ? static_cast<std::uint64_t>(video_seed) : seed;
  }
  // Every scenario the data set draws: success, then the failure and OOD lists.
  std::vector<Scenario> all_scenarios() const;
  // The render options of the selected scale (frame size and duration overrides applied).
  RenderOptions render_for_scale() const;
  const ScaleOptions& selected_scale() const;  // ConfigError-free: validated on read
};

// Reads the top-level `seed` and the `synth` section. Range errors name file, line and key.
SynthOptions synth_options_from(const Section& root);

// "micro|paper|quick": the names of the scales, for messages.
std::string scale_names(const std::map<std::string, ScaleOptions>& scales);

// The built-in sizes: the paper's split (its listed counts, which add to 257 videos although the
// paper's text says 290), about a tenth of it, and a few short videos.
std::map<std::string, ScaleOptions> default_scales();

}  // namespace wmfc::synth

// Renders one inspection video: plans the scene, the operator's trajectory and the scenario's
// perturbation from a seed, computes the per-frame ground truth, checks that it shows the
// scenario (and nothing else), and draws the frames.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "simulator/photos.h"
#include "simulator/readability.h"
#include "simulator/scenario.h"

namespace wmfc::synth {

// Nuisances every video gets, whatever its class (so no single frame statistic gives the
// class away). Pixel quantities are for a 360-pixel-high frame and scale with the height.
struct NuisanceOptions {
  double read_noise_min = 1.0, read_noise_max = 4.0;  // sensor noise std, 8-bit levels
  int jpeg_quality_min = 40, jpeg_quality_max = 90;   // per-video JPEG quality; 0 = off
  double jpeg_rate = 0.5;        // share of videos JPEG-compressed before the mp4 encoder
  double exposure_drift = 0.08;  // amplitude of the slow auto-exposure drift
  double vignette_max = 0.35;
  double minor_occluder_rate = 0.2;      // small object near the dial covering < 6 % of it
  double background_shadow_rate = 0.15;  // a shadow that crosses the scene but not the dial
  bool motion_blur = true;               // blur from camera motion during the exposure
  // Success videos: this share carries one mild shadow, glare, blur or dimming, of strength up to
  // mild_condition_max (the scale of FrameTruth::perturbation), still readable.
  double mild_condition_rate = 0.4;
  double mild_condition_max = 0.45;
};

struct VideoSpec;

struct RenderOptions {
  cv::Size frame{640, 360};
  double fps = 10.0;
  double duration_s = 10.0;
  double wide_angle_max_deg = 75.0;  // the most oblique wide_angle view (severity 1)
  OnsetRules onset;
  NuisanceOptions nuisance;
  ReadabilityOptions readability;
  // When set, a draw whose rendered frames read as its class says is stored by this (written
  // where the data set keeps it, through the video codec), which returns the frames as stored;
  // a draw whose stored frames read otherwise is redrawn too (readability.enforce), so the
  // stored video agrees with its label as well (`wmfc synth readability`).
  std::function<std::vector<cv::Mat>(const VideoSpec&, const std::vector<cv::Mat>&)> store;
  int frames() const;
};

struct Station;  // site.h

struct VideoSpec {
  std::string id;
  Scenario scenario = Scenario::kSuccess;
  double severity = 0.0;  // [0,1]; 0 = subtle
  std::uint64_t seed = 0;
  bool photo_backed = false;  // try a photo-backed scene first (no station)
  // The station this video inspects (site.h): its scene stays, every redraw draws only what the
  // video draws. Null: a new scene from the video's seed (the unseen-site regime).
  std::shared_ptr<const Station> station;
};

struct RenderedVideo {
  std::vector<cv::Mat> frames;    // BGR, options.frame size; empty when pixels were not asked
  std::vector<FrameTruth> truth;  // one per frame
  int onset_frame = 0;
  double onset_s = 0.0;
  std::string scene;  // "procedural:<wall>" or the photo's file name
  bool photo = false;
  int attempts = 1;              // draws needed until the video showed its scenario
  int label_redraws = 0;         // of them, draws whose readability disagreed with the class
  VideoReadability readability;  // the gauge reader on the last second (when pixels were drawn)
  bool stored = false;           // options.store wrote these frames
};

// Deterministic in (spec, options, photos). A draw whose ground truth does not show the
// scenario (scenario_holds), or whose frames read otherwise than its class says
// (label_agrees, when options.readability.enforce), is redrawn from a derived seed; a photo-backed
// draw that does not fit its photo falls back to a procedural scene after a few tries (a
// station's video never leaves its station: every redraw keeps the station's scene). `pixels =
// false` skips painting and drawing (ground truth only). Throws RuntimeError when no draw works.
RenderedVideo render_video(const VideoSpec& spec, const RenderOptions& options,
                           const PhotoLibrary* photos, bool pixels = true);

}  // namespace wmfc::synth

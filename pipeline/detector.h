// Setup shared by `wmfc calibrate`, `eval`, `monitor` and `serve`: the frozen tokenizer and the
// two trained world models of an experiment, each wrapped in a PairScorer, plus the provenance
// hashes that tie a bands file to exactly these models.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calibration/bands.h"
#include "calibration/scorer.h"
#include "core/manifest.h"
#include "core/progress.h"
#include "models/latent_cache.h"
#include "pipeline/experiment.h"

namespace wmfc {

struct DetectorModels {
  std::shared_ptr<Tokenizer> tokenizer;
  std::shared_ptr<PairScorer> success;
  std::shared_ptr<PairScorer> failure;
  Provenance provenance;  // hashes of the config sections, tokenizer and checkpoints loaded

  PairScorer& scorer(VideoClass model) const;
};

// The best.pt of a `wmfc train` run folder; UsageError naming the folder when it is missing.
std::filesystem::path best_checkpoint(const std::filesystem::path& run);

// Hash of everything that determines the scores: the resolved data, tokenizer, world_model, loss
// and calibration sections (Config::resolved_yaml_of), without paths and calibration.quantiles.
std::string scoring_config_hash(const Experiment& e);

// Loads the tokenizer and both runs' best.pt (architecture checked) into scorers of `metrics`.
DetectorModels load_detector_models(const Experiment& e, const std::vector<std::string>& metrics);

// Hands the bands' statistics to the scorers that need them.
void attach_statistics(DetectorModels& models, const Bands& bands);

// The detector that `bands` were calibrated for, ready to score `metrics`: the tokenizer and both
// world models of `e` (load_detector_models), checked to be the models the bands record
// (check_provenance: DataError naming the bands file otherwise), with the bands' statistics
// attached. The one place eval, monitor, serve and the public API (Detector::load) open models.
DetectorModels open_detector(const Bands& bands, const std::vector<std::string>& metrics,
                             const Experiment& e);
// The same with the experiment the bands record (experiment_of), as a run folder copied to a
// robot holds it.
DetectorModels open_detector(const Bands& bands, const std::vector<std::string>& metrics);

// Logs infinite_threshold_notes (calibration/bands.h) of `metrics` at `quantiles`: one line per
// cause, a warning when the detectors' own thresholds are +inf, an info line when only the
// coverage table's are.
void log_threshold_notes(const Bands& bands, const std::vector<std::string>& metrics,
                         const std::vector<double>& quantiles);

// The experiment recorded in a bands file (for monitor and serve). DataError naming the file
// when it records none.
Experiment experiment_of(const Bands& bands);

// One video, ready for PairScorer::score_video.
struct ScoringVideo {
  torch::Tensor latents;         // [T,C,h,w] float32
  torch::Tensor frames;          // [T,3,H,W] uint8, or undefined
  torch::Tensor features;        // [T,7] float64 frame statistics, or undefined
  std::vector<double> readings;  // the reader's score of each kept frame, or empty
};
// `readings`: read every kept frame with the gauge reader, at data.resolution (kModel) or at the
// video's own resolution (kSource: the video is decoded without the resize, and the frames at
// data.resolution are resized from those, as read_video resizes them; a video whose latents are
// not cached yet is decoded once more to encode it; `reader_rim`: reader_scores' weigh_by_rim).
// DataError naming the video when it has fewer than two kept frames (no pair to score).
ScoringVideo load_scoring_video(const ManifestEntry& entry, LatentCache& cache,
                                const DataOptions& data, bool frames, bool features,
                                std::optional<ReaderResolution> readings = std::nullopt,
                                bool reader_rim = false);

// Runs task(index, video) for every video, `workers` at once (0 = one per --threads thread, never
// more than there are videos), each on an equal share of the threads; advances `progress` after
// each video. Two videos on one thread each run faster than one video on two threads
// (docs/calibration.md). The first error a task throws is rethrown (core/parallel.h).
void for_each_video(const std::vector<const ManifestEntry*>& videos, int workers,
                    Progress& progress,
                    const std::function<void(std::size_t index, const ManifestEntry& video)>& task);
}  // namespace wmfc

// The `calibration:` config section → CalibrationOptions.
//
//   calibration:
//     quantiles: [0.90, 0.95, 1.00]   # levels q = 1 - alpha whose thresholds bands.json stores
//     quantile_method: empirical      # rule of the detectors' thresholds (accuracy and detection-
//                                     # time tables, monitor, serve): empirical = the ceil(nq)-th
//                                     # score, the paper's rule | conformal = the ceil((n+1)q)-th;
//                                     # the coverage table always uses the conformal one
//     test: one_sided                 # one_sided: the trajectory maximum against η (the paper) |
//                                     # two_sided: also the trajectory minimum against a lower
//                                     # η, each tail at level (1+q)/2
//     band: constant                  # constant: one η for the whole trajectory (the paper) |
//                                     # functional: per pair μ_t + h·σ_t, μ_t and σ_t from the
//                                     # statistics split's scores (calibration/bands.h)
//     band_window: 1                  # pairs of the trailing mean the band compares: at pair t
//                                     # the mean of the last min(w, t+1) (standardised) scores;
//                                     # 1 = the pair's own score (the paper)
//     band_statistic: extremes        # what a band tests of a trajectory: extremes = the
//                                     # maximum (two-sided: and minimum) of its banded values,
//                                     # the running one live (the paper) | last = its last
//                                     # value, the state it ends in; the current one live
//     band_reference: trajectory      # what pair t is compared with: trajectory = the
//                                     # calibration videos' statistics of their whole
//                                     # trajectories (the paper) | pair = their statistics of
//                                     # their first t+1 pairs, a conformal band per pair
//     stats_split: train              # split μ/Σ̂/PCA are fitted on; calib = the paper's variant
//     pca_dims: 64                    # PCA subspace of mahalanobis and pca_residual; full = no
//                                     # PCA (small dims; no pca_residual)
//     pca_solver: auto                # auto | exact | randomized
//     latent_std_window: 8            # frames in the causal latent_std window
//     reader_resolution: model        # frames the reader score reads: model = at
//                                     # data.resolution, as the world models see them | source =
//                                     # as the video or camera gives them, before that resize
//     reader_rim: false               # the reader score weighs each frame's confidence by the
//                                     # share of the dial's rim that shows (1 − confidence ×
//                                     # rim_support): a reading through an occluder counts less
//     knn_neighbours: 10              # k of knn_distance: the distance to the k-th nearest
//                                     # latent of the statistics split (its bank)
//     latent_stats_tail: 0            # latents of each statistics video the latent statistics
//                                     # (μ, PCA, Σ̂, the kNN bank) are fitted on: its last N;
//                                     # 0 = every latent
//     frame_stats_tail: 0             # frames of each statistics video the frame statistics'
//                                     # μ and Σ̂ are fitted on: its last N; 0 = every frame
//     metrics: [reconstruction_error, latent_pred_error, ...]   # default: all eleven (scores.h),
//                                     # without pca_residual when pca_dims is full; pca_residual
//                                     # needs pca_dims below the latent dimension
//     tokenizer_precision: auto       # auto | float32 | bfloat16: the frozen tokenizer's
//                                     # arithmetic when scoring (the decode of x̂ and the
//                                     # perceptual features); auto = bfloat16 where the CPU
//                                     # computes it natively
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calibration/bands.h"
#include "calibration/conformal.h"
#include "calibration/scores.h"
#include "calibration/statistics.h"
#include "core/config.h"
#include "core/manifest.h"
#include "models/tokenizer.h"

namespace wmfc {

struct CalibrationOptions {
  std::vector<double> quantiles = {0.90, 0.95, 1.00};
  QuantileMethod quantile_method = QuantileMethod::kEmpirical;
  ScoreTest test = ScoreTest::kOneSided;
  BandShape band = BandShape::kConstant;
  std::int64_t band_window = 1;
  BandStatistic band_statistic = BandStatistic::kExtremes;
  BandReference band_reference = BandReference::kTrajectory;
  Split stats_split = Split::kTrain;
  LatentStatsOptions statistics;  // pca_dims, solver (seed: set from the `seed` section)
  std::int64_t latent_std_window = 8;
  ReaderResolution reader_resolution = ReaderResolution::kModel;
  bool reader_rim = false;
  std::int64_t knn_neighbours = 10;
  std::int64_t latent_stats_tail = 0;  // 0: every latent of each statistics video
  std::int64_t frame_stats_tail = 0;   // 0: every frame of each statistics video
  std::vector<std::string> metrics;    // metric keys, table order
  InferencePrecision tokenizer_precision = InferencePrecision::kFloat32;  // `auto` resolved
};

// Range and choice errors carry the Section's "file:line: calibration.key: ..." prefix.
// `class_head`: the world models have a class head (world_model.class_head): the default metric
// list then includes its score; without one a list that names class_head is refused.
CalibrationOptions calibration_options_from(const Section& section, bool class_head = false);

// Checks a list of quantile levels: each in (0, 1], no duplicates; sorted ascending on return.
// `fail(message)` reports the problem (a Section::fail bound to the key, or a UsageError thrower).
std::vector<double> checked_quantiles(std::vector<double> quantiles,
                                      const std::function<void(const std::string&)>& fail);

}  // namespace wmfc

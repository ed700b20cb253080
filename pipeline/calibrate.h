// Calibration (`wmfc calibrate`, DESIGN §5): each model's latent and frame statistics fitted on
// its statistics split, its calibration split scored, the conformal bands of every metric.
#pragma once

#include "calibration/bands.h"
#include "core/manifest.h"
#include "pipeline/detector.h"
#include "pipeline/experiment.h"
#include "models/latent_cache.h"

namespace wmfc {

// The bands of e.calibration.options.metrics for `models` (whose scorers receive the fitted
// statistics): per model, the trajectory maximum (and minimum, two-sided) of every calibration
// video, `workers` videos at once (0 = one per thread). The bands record the models' provenance
// and the experiment with its paths relative to the folder of e.calibration.bands; they are not
// written here. DataError naming the manifest when a model has no statistics or calibration
// videos. In a data-parallel job every rank fits the statistics and scores its share of the
// calibration videos; the bands returned on rank 0 are complete, elsewhere they hold no metrics.
Bands calibrate(const Experiment& e, DetectorModels& models, const Manifest& manifest,
                LatentCache& cache, int workers);

}  // namespace wmfc

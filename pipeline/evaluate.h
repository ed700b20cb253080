// Evaluation (`wmfc eval`): every test video scored by both world models and decided per metric
// and quantile, the rows the tables and result files are made of (eval/tables.h, eval/report.h).
#pragma once

#include <string>
#include <vector>

#include "calibration/bands.h"
#include "core/manifest.h"
#include "pipeline/detector.h"
#include "pipeline/experiment.h"
#include "eval/report.h"
#include "eval/tables.h"
#include "models/latent_cache.h"

namespace wmfc {

struct EvaluationRows {
  std::vector<PerVideoRow> decisions;  // per test video, metric and quantile, in manifest order
  std::vector<FrameScoreRow> frames;   // per test video, metric, model and frame pair
};

// Decides every test video of `manifest` with the decision functions of `metrics` at
// e.eval.options.quantiles (the bands' statistics already attached to `models`, provenance
// checked), `workers` videos at once (0 = one per thread). The rows do not depend on which
// worker finished first. DataError naming the manifest when its test split is empty. In a
// data-parallel job each rank scores its share of the videos (pipeline/shard.h) and the rows are
// returned on rank 0; the other ranks return none.
EvaluationRows evaluate(const Experiment& e, const Bands& bands, const DetectorModels& models,
                        const std::vector<std::string>& metrics, const Manifest& manifest,
                        LatentCache& cache, int workers);

}  // namespace wmfc

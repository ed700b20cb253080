// The `eval:` config section → EvalOptions.
//
//   eval:
//     quantiles: [0.90, 0.95, 1.00]   # levels evaluated (`wmfc eval --quantile` overrides)
//     detection_quantile: 0.95        # detection-time table level; absent: 0.95 when it is
//                                     # evaluated (the paper's), else the lowest level; with one
//                                     # level evaluated, that level (eval/tables.h)
//     class_at: detection             # detection: class at k̂ (DESIGN §4) | end: whole trajectory
//     combinations: []                # detectors of several scores, each "rule(metric+…)"
//                                     # (eval/combination.h), e.g. "bonferroni(frame_stats+
//                                     # latent_pred_error)": a row of every table beside the
//                                     # metrics; their metrics must be evaluated
//     detector: latent_pred_error     # the metric or combination whose decision verdict.json
//                                     # reports (one of those evaluated)
//     undecided: pvalue               # how a video inside both bands is read: pvalue, by the
//                                     # larger conformal p-value (tie → success); or a class,
//                                     # success | failure (still counted as undecided)
//     ceiling: FILE                   # optional: a studies/ceiling.py result (kind
//                                     # wmfc-ceiling) whose accuracies verdict.json reports
//     score_cache: DIR                # optional: keep each test video's per-pair scores there
//                                     # and reuse them while the bands, metrics and video are
//                                     # the same (pipeline/score_cache.h)
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/config.h"
#include "eval/combination.h"
#include "eval/tables.h"

namespace wmfc {

struct EvalOptions {
  std::vector<double> quantiles = {0.90, 0.95, 1.00};
  TableOptions tables;  // readout, detection_quantile, undecided_as (eval.undecided)
  std::vector<Combination> combinations;
  std::string detector = "latent_pred_error";  // a metric key or a combination's key()
  std::optional<std::filesystem::path> ceiling;
  std::optional<std::filesystem::path> score_cache;
};

EvalOptions eval_options_from(const Section& section);

}  // namespace wmfc

// The `eval:` config section → EvalOptions.
//
//   eval:
//     quantiles: [0.90, 0.95, 1.00]   # levels evaluated (`wmfc eval --quantile` overrides)
//     detection_quantile: 0.95        # detection-time table level; absent: 0.95 when it is
//                                     # evaluated (the paper's), else the lowest level; with one
//                                     # level evaluated, that level (eval/tables.h)
//     class_at: detection             # detection: class at k̂ (DESIGN §4) | end: whole trajectory
#pragma once

#include <vector>

#include "core/config.h"
#include "eval/tables.h"

namespace wmfc {

struct EvalOptions {
  std::vector<double> quantiles = {0.90, 0.95, 1.00};
  TableOptions tables;  // readout, detection_quantile
};

EvalOptions eval_options_from(const Section& section);

}  // namespace wmfc

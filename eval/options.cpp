#include "eval/options.h"

#include <algorithm>

#include "calibration/options.h"
#include "calibration/scores.h"
#include "core/errors.h"

namespace wmfc {

EvalOptions eval_options_from(const Section& s) {
  EvalOptions o;
  o.quantiles = checked_quantiles(s.numbers("quantiles", o.quantiles),
                                  [&](const std::string& m) { s.fail("quantiles", m); });
  if (s.has("detection_quantile")) {  // absent: 0.95 when evaluated, else the lowest level
    o.tables.detection_quantile = s.in_range("detection_quantile", 0.95, 0.0, 1.0);
    if (!(*o.tables.detection_quantile > 0.0)) {
      s.fail("detection_quantile", "must be in (0, 1], got 0");
    }
  }
  o.tables.readout = *parse_class_readout(s.choice("class_at", "detection", {"detection", "end"}));
  for (const std::string& text : s.texts("combinations", {})) {
    try {
      o.combinations.push_back(parse_combination(text));
    } catch (const ConfigError& e) {
      s.fail("combinations", e.what());
    }
  }
  o.detector = s.text("detector", o.detector);
  if (is_combination_key(o.detector)) {
    try {
      o.detector = parse_combination(o.detector).key();
    } catch (const ConfigError& e) {
      s.fail("detector", e.what());
    }
    const bool listed = std::any_of(o.combinations.begin(), o.combinations.end(),
                                    [&](const Combination& c) { return c.key() == o.detector; });
    if (!listed) s.fail("detector", "'" + o.detector + "' is not among eval.combinations");
  } else if (!parse_metric(o.detector)) {
    s.fail("detector", "unknown metric '" + o.detector + "'");
  }
  std::vector<std::string> readings = {"pvalue"};
  for (const VideoClass c : kModelClasses)
    readings.emplace_back(to_string(c));
  const std::string undecided = s.choice("undecided", "pvalue", readings);
  if (undecided != "pvalue") o.tables.undecided_as = parse_video_class(undecided);
  if (s.has("ceiling")) o.ceiling = s.path("ceiling", "");
  if (s.has("score_cache")) o.score_cache = s.path("score_cache", "");
  return o;
}

}  // namespace wmfc

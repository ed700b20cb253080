#include "calibration/options.h"

#include <fmt/format.h>
#include <algorithm>

#include "calibration/scores.h"
#include "core/errors.h"
#include "core/runtime.h"

namespace wmfc {

std::vector<double> checked_quantiles(std::vector<double> quantiles,
                                      const std::function<void(const std::string&)>& fail) {
  if (quantiles.empty()) fail("needs at least one quantile");
  for (double q : quantiles) {
    if (!(q > 0.0 && q <= 1.0))
      fail("each quantile must be in (0, 1], got " + fmt::format("{}", q));
  }
  std::sort(quantiles.begin(), quantiles.end());
  if (std::adjacent_find(quantiles.begin(), quantiles.end()) != quantiles.end()) {
    fail("quantiles must be distinct");
  }
  return quantiles;
}

CalibrationOptions calibration_options_from(const Section& s, bool class_head) {
  CalibrationOptions o;
  o.quantiles = checked_quantiles(s.numbers("quantiles", o.quantiles),
                                  [&](const std::string& m) { s.fail("quantiles", m); });
  o.quantile_method =
      *parse_quantile_method(s.choice("quantile_method", "empirical", {"empirical", "conformal"}));
  o.test = *parse_score_test(s.choice("test", "one_sided", {"one_sided", "two_sided"}));
  o.band = *parse_band_shape(s.choice("band", "constant", {"constant", "functional"}));
  o.band_window = s.int_in_range("band_window", 1, 1, 100000);
  o.band_statistic =
      *parse_band_statistic(s.choice("band_statistic", "extremes", {"extremes", "last"}));
  o.band_reference =
      *parse_band_reference(s.choice("band_reference", "trajectory", {"trajectory", "pair"}));
  o.stats_split = *parse_split(s.choice("stats_split", "train", {"train", "calib"}));

  const std::string dims = s.text("pca_dims", "64");
  if (dims == "full") {
    o.statistics.pca_dims = 0;
  } else {
    std::size_t used = 0;
    long long k = 0;
    try {
      k = std::stoll(dims, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != dims.size() || k < 1) {
      s.fail("pca_dims", "must be a positive integer or 'full', got '" + dims + "'");
    }
    o.statistics.pca_dims = k;
  }
  const std::string solver = s.choice("pca_solver", "auto", {"auto", "exact", "randomized"});
  o.statistics.solver = solver == "exact"        ? PcaSolver::kExact
                        : solver == "randomized" ? PcaSolver::kRandomized
                                                 : PcaSolver::kAuto;
  o.latent_std_window = s.int_in_range("latent_std_window", 8, 2, 100000);
  o.reader_resolution = s.choice("reader_resolution", "model", {"model", "source"}) == "source"
                            ? ReaderResolution::kSource
                            : ReaderResolution::kModel;
  o.reader_rim = s.boolean("reader_rim", false);
  o.knn_neighbours = s.int_in_range("knn_neighbours", 10, 1, 1000000);
  o.latent_stats_tail = s.int_in_range("latent_stats_tail", 0, 0, 100000);
  o.frame_stats_tail = s.int_in_range("frame_stats_tail", 0, 0, 100000);

  std::vector<std::string> all;
  for (Metric m : all_metrics())
    all.push_back(metric_key(m));
  // Without PCA there is no residual: the default list then leaves pca_residual out, and a list
  // that names it is refused below.
  std::vector<std::string> defaults;
  for (Metric m : default_metrics())
    defaults.push_back(metric_key(m));
  if (class_head) defaults.push_back(metric_key(Metric::kClassHead));  // sorted below
  if (o.statistics.pca_dims == 0) {
    defaults.erase(std::find(defaults.begin(), defaults.end(), metric_key(Metric::kPcaResidual)));
  }
  o.metrics = s.texts("metrics", defaults);
  if (o.metrics.empty()) s.fail("metrics", "needs at least one metric");
  for (const auto& key : o.metrics) {
    if (!parse_metric(key)) {
      std::string list;
      for (const auto& k : all)
        list += (list.empty() ? "" : "|") + k;
      s.fail("metrics", "unknown metric '" + key + "', expected one of " + list);
    }
  }
  if (!class_head &&
      std::find(o.metrics.begin(), o.metrics.end(), "class_head") != o.metrics.end()) {
    s.fail("metrics",
           "class_head needs world models with a class head; set world_model.class_head: true "
           "(and train them with train.head_weight > 0) or drop class_head");
  }
  const std::string precision =
      s.choice("tokenizer_precision", "auto", {"auto", "float32", "bfloat16"});
  o.tokenizer_precision = precision == "bfloat16"          ? InferencePrecision::kBFloat16
                          : precision == "float32"         ? InferencePrecision::kFloat32
                          : native_bfloat16_flag().empty() ? InferencePrecision::kFloat32
                                                           : InferencePrecision::kBFloat16;
  if (o.statistics.pca_dims == 0 &&
      std::find(o.metrics.begin(), o.metrics.end(), "pca_residual") != o.metrics.end()) {
    s.fail("metrics",
           "pca_residual needs a PCA subspace, but pca_dims is 'full' (no residual); set "
           "calibration.pca_dims or drop pca_residual");
  }
  std::stable_sort(o.metrics.begin(), o.metrics.end(),
                   [](const auto& a, const auto& b) { return metric_order(a) < metric_order(b); });
  if (std::adjacent_find(o.metrics.begin(), o.metrics.end()) != o.metrics.end()) {
    s.fail("metrics", "lists a metric twice");
  }
  return o;
}

}  // namespace wmfc

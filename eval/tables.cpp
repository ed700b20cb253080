#include "eval/tables.h"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include "calibration/scores.h"
#include "core/errors.h"

namespace wmfc {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPaperDetectionQuantile = 0.95;

bool same_quantile(double a, double b) {
  return std::fabs(a - b) <= 1e-9;
}

std::string row_name(const PerVideoRow& r) {
  return "video '" + r.id + "', metric '" + r.metric + "', q=" + fmt::format("{}", r.quantile);
}

// Rows of one (metric, quantile), in input order.
struct Group {
  std::string metric;
  double quantile;
  std::vector<const PerVideoRow*> rows;
};

std::vector<Group> group_rows(const std::vector<PerVideoRow>& rows,
                              std::vector<std::string>& metrics, std::vector<double>& quantiles) {
  for (const auto& r : rows) {
    if (std::find(metrics.begin(), metrics.end(), r.metric) == metrics.end())
      metrics.push_back(r.metric);
    if (std::none_of(quantiles.begin(), quantiles.end(),
                     [&](double q) { return same_quantile(q, r.quantile); })) {
      quantiles.push_back(r.quantile);
    }
  }
  std::stable_sort(metrics.begin(), metrics.end(), [](const auto& a, const auto& b) {
    return std::make_tuple(metric_order(a), a) < std::make_tuple(metric_order(b), b);
  });
  std::sort(quantiles.begin(), quantiles.end());
  std::vector<Group> groups;
  for (const auto& m : metrics) {
    for (double q : quantiles)
      groups.push_back({m, q, {}});
  }
  for (const auto& r : rows) {
    const auto mi = std::find(metrics.begin(), metrics.end(), r.metric) - metrics.begin();
    const auto qi = std::find_if(quantiles.begin(), quantiles.end(),
                                 [&](double q) { return same_quantile(q, r.quantile); }) -
                    quantiles.begin();
    groups[static_cast<std::size_t>(mi) * quantiles.size() + static_cast<std::size_t>(qi)]
        .rows.push_back(&r);
  }
  return groups;
}

// A video's trajectory maxima and minima under every model; NaN minima (not recorded) compare
// equal.
bool same_trajectory(const PerVideoRow& a, const PerVideoRow& b) {
  const auto same = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  for (const auto& [c, r] : a.classes) {
    if (!(r.score == b.classes[c].score && same(r.min, b.classes[c].min))) return false;
  }
  return true;
}

void validate(const std::vector<PerVideoRow>& rows, const std::vector<Group>& groups) {
  if (rows.empty()) throw DataError("per-video results: no rows");
  std::set<std::tuple<std::string, std::string, long long>> seen;
  std::map<std::pair<std::string, std::string>, const PerVideoRow*> first_of_video;
  for (const auto& r : rows) {
    const auto key = std::make_tuple(r.id, r.metric, std::llround(r.quantile * 1e9));
    if (!seen.insert(key).second)
      throw DataError("per-video results: " + row_name(r) + " appears twice");
    for (const auto& [c, cr] : r.classes) {
      if (r.fired(c) == std::isnan(cr.fired_s)) {
        throw DataError("per-video results: " + row_name(r) +
                        ": a detector's firing time must be given exactly when its score exceeds "
                        "its threshold");
      }
    }
    const auto [it, inserted] = first_of_video.emplace(std::make_pair(r.id, r.metric), &r);
    if (!inserted && !same_trajectory(*it->second, r)) {
      throw DataError("per-video results: " + row_name(r) +
                      ": trajectory scores differ from the same video's row at another quantile");
    }
  }
  for (const auto& r : rows) {
    if (r.method != rows.front().method) {
      throw DataError("per-video results: " + row_name(r) + " uses the " + to_string(r.method) +
                      " threshold rule, " + row_name(rows.front()) + " the " +
                      to_string(rows.front().method) + " one; every table needs one rule");
    }
    if (r.test != rows.front().test) {
      throw DataError("per-video results: " + row_name(r) + " uses a " + to_string(r.test) +
                      " test, " + row_name(rows.front()) + " a " + to_string(rows.front().test) +
                      " one; every table needs one test");
    }
  }
  std::set<std::string> reference;
  for (const auto* r : groups.front().rows)
    reference.insert(r->id);
  for (const auto& g : groups) {
    std::set<std::string> ids;
    for (const auto* r : g.rows)
      ids.insert(r->id);
    if (ids != reference) {
      throw DataError("per-video results: metric '" + g.metric +
                      "' at q=" + fmt::format("{}", g.quantile) + " covers " +
                      std::to_string(ids.size()) + " videos, metric '" + groups.front().metric +
                      "' at q=" + fmt::format("{}", groups.front().quantile) + " covers " +
                      std::to_string(reference.size()) + "; every table needs the same videos");
    }
  }
}

AccuracyRow accuracy_row(const Group& g, ClassReadout readout) {
  AccuracyRow row;
  row.metric = g.metric;
  for (const auto* r : g.rows) {
    const VideoClass decided = r->decision(readout);
    ++row.videos;
    if (r->undecided) ++row.undecided;
    if (r->video_class == VideoClass::kOod) {
      row.ood_total.total++;
      row.ood_total.hits += decided == VideoClass::kOod;
      for (auto [c, rate] : row.ood_by) {
        rate.total++;
        rate.hits += r->fired(c);
      }
    } else {
      Rate& rate = row.class_total[r->video_class];
      rate.total++;
      rate.hits += decided == r->video_class;
    }
  }
  return row;
}

DetectionRow detection_row(const Group& g) {
  PerClass<std::vector<double>> ood, other;  // k̂_c − k_human per detector c
  std::int64_t n_ood = 0;
  PerClass<std::int64_t> n_other;
  for (const auto* r : g.rows) {
    const bool is_ood = r->video_class == VideoClass::kOod;
    n_ood += is_ood;
    for (const auto& [c, cr] : r->classes) {
      if (!is_ood && r->video_class == c) continue;  // c's own videos are not in the table
      if (!is_ood) ++n_other[c];
      if (r->fired(c)) (is_ood ? ood : other)[c].push_back(cr.fired_s - r->onset_s);
    }
  }
  DetectionRow row;
  row.metric = g.metric;
  for (VideoClass c : kModelClasses) {
    row.ood_by[c] = mean_and_standard_error(ood[c], n_ood);
    row.other_by[c] = mean_and_standard_error(other[c], n_other[c]);
  }
  return row;
}

AurocRow auroc_row(const Group& g) {
  // Per model m, the trajectory scores of the videos of each class.
  PerClass<std::map<VideoClass, std::vector<double>>> scores;
  for (const auto* r : g.rows) {
    for (const auto& [m, cr] : r->classes)
      scores[m][r->video_class].push_back(cr.score);
  }
  AurocRow row;
  row.metric = g.metric;
  for (auto [m, a] : row.classes) {
    auto& of = scores[m];
    std::vector<double> other;
    for (VideoClass c : kModelClasses) {
      if (c != m) other.insert(other.end(), of[c].begin(), of[c].end());
    }
    std::vector<double> rest = other;
    rest.insert(rest.end(), of[VideoClass::kOod].begin(), of[VideoClass::kOod].end());
    a.vs_ood = auroc(of[m], of[VideoClass::kOod]);
    a.vs_other = auroc(of[m], other);
    a.vs_rest = auroc(of[m], rest);
  }
  return row;
}

CoverageRow coverage_row(const Group& g) {
  CoverageRow row;
  row.metric = g.metric;
  for (const auto* r : g.rows) {
    if (r->video_class == VideoClass::kOod) continue;
    CoverageCell& cell = row.classes[r->video_class];
    const ClassRow& own = r->classes[r->video_class];
    // The conformal η, whatever rule decides; NaN (not recorded) leaves the cell empty.
    if (std::isnan(own.eta_conformal)) continue;
    cell.total++;
    cell.covered += !leaves_band(own.score, own.min, own.eta_conformal, own.eta_conformal_low);
  }
  const PerVideoRow& any = *g.rows.front();
  for (auto [c, cell] : row.classes) {
    const std::int64_t n = any.classes[c].n;
    cell.n_calibration = n;
    // One-sided, P(inside) = k/(n+1) with k = ⌈(n+1)q⌉. Two-sided, each tail's miss rate is at
    // most α/2 and at least α/2 − 1/(n+1), so P(inside) lies in [q, (1+q)/2 + 1/(n+1)].
    const double slack = 1.0 / (static_cast<double>(n) + 1.0);
    cell.band_low = g.quantile;
    cell.band_high = any.test == ScoreTest::kOneSided
                         ? g.quantile + slack
                         : std::min(1.0, tail_level(g.quantile, any.test) + slack);
  }
  return row;
}

ThresholdRow threshold_row(const std::vector<const Group*>& groups) {
  ThresholdRow row;
  row.metric = groups.front()->metric;
  const PerVideoRow& first = *groups.front()->rows.front();
  for (auto [c, n] : row.n)
    n = first.classes[c].n;
  for (const Group* g : groups) {
    const PerVideoRow& r = *g->rows.front();
    ThresholdCell cell;
    cell.quantile = g->quantile;
    for (auto [c, t] : cell.classes) {
      const ClassRow& cr = r.classes[c];
      t = {cr.eta, cr.eta_low, cr.eta_conformal, cr.eta_conformal_low};
    }
    row.cells.push_back(cell);
  }
  return row;
}

}  // namespace

bool PerVideoRow::fired(VideoClass c) const {
  const ClassRow& r = classes[c];
  return leaves_band(r.score, r.min, r.eta, r.eta_low);
}

PerVideoRow per_video_row(const ManifestEntry& video, const VideoDecision& d) {
  PerVideoRow r;
  r.id = video.id;
  r.video_class = video.video_class;
  r.scenario = video.scenario;
  r.fps = video.fps;
  r.onset_s = video.onset_s;
  r.metric = d.metric;
  r.quantile = d.quantile;
  r.method = d.method;
  r.test = d.test;
  r.pairs = d.pairs;
  r.k_hat_s = d.detection.seconds;
  r.k_hat_frame = d.detection.frame;
  r.decision_at_detection = d.at_detection;
  r.decision_at_end = d.at_end;
  r.undecided = d.undecided;
  for (auto [c, cr] : r.classes) {
    const ClassDecision& cd = d.classes[c];
    cr.n = cd.n;
    cr.eta = cd.eta.eta;
    cr.eta_low = cd.eta_low.eta;
    cr.eta_conformal = cd.eta_conformal.eta;
    cr.eta_conformal_low = cd.eta_conformal_low.eta;
    cr.score = cd.score;
    cr.min = cd.min;
    cr.p = cd.p;
    cr.fired_s = cd.firing.seconds;
  }
  return r;
}

double Rate::percent() const {
  return total == 0 ? kNaN : 100.0 * static_cast<double>(hits) / static_cast<double>(total);
}

MeanSe mean_and_standard_error(const std::vector<double>& values, std::int64_t total) {
  MeanSe out;
  out.count = static_cast<std::int64_t>(values.size());
  out.total = total;
  out.mean = out.se = kNaN;
  if (values.empty()) return out;
  double sum = 0.0;
  for (double v : values)
    sum += v;
  out.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return out;
  double squares = 0.0;
  for (double v : values)
    squares += (v - out.mean) * (v - out.mean);
  const double n = static_cast<double>(values.size());
  out.se = std::sqrt(squares / (n - 1.0)) / std::sqrt(n);
  return out;
}

double auroc(const std::vector<double>& negatives, const std::vector<double>& positives) {
  if (negatives.empty() || positives.empty()) return kNaN;
  std::vector<std::pair<double, bool>> all;  // (score, is positive)
  for (double s : negatives)
    all.emplace_back(s, false);
  for (double s : positives)
    all.emplace_back(s, true);
  for (const auto& [s, positive] : all) {
    if (std::isnan(s)) throw DataError("AUROC of a NaN score");
  }
  std::sort(all.begin(), all.end());
  double positive_rank_sum = 0.0;
  for (std::size_t i = 0; i < all.size();) {
    std::size_t j = i;
    while (j < all.size() && all[j].first == all[i].first)
      ++j;
    const double average_rank = 0.5 * static_cast<double>(i + 1 + j);  // ranks i+1 … j
    for (std::size_t t = i; t < j; ++t) {
      if (all[t].second) positive_rank_sum += average_rank;
    }
    i = j;
  }
  const double np = static_cast<double>(positives.size());
  const double nn = static_cast<double>(negatives.size());
  return (positive_rank_sum - np * (np + 1.0) / 2.0) / (np * nn);
}

double CoverageCell::coverage() const {
  return total == 0 ? kNaN : static_cast<double>(covered) / static_cast<double>(total);
}

bool CoverageCell::inside() const {
  const double c = coverage();
  return c >= band_low - 1e-12 && c <= band_high + 1e-12;
}

std::optional<double> detection_quantile(const TableOptions& options,
                                         const std::vector<double>& quantiles) {
  if (quantiles.empty()) return std::nullopt;
  if (quantiles.size() == 1) return quantiles.front();
  // The evaluated level equal to `level`, if any.
  const auto evaluated = [&](double level) -> std::optional<double> {
    const auto it = std::find_if(quantiles.begin(), quantiles.end(),
                                 [&](double q) { return same_quantile(q, level); });
    return it == quantiles.end() ? std::nullopt : std::optional<double>(*it);
  };
  if (options.detection_quantile) return evaluated(*options.detection_quantile);
  return evaluated(kPaperDetectionQuantile).value_or(quantiles.front());
}

EvalReport build_report(const std::vector<PerVideoRow>& rows, const TableOptions& options) {
  EvalReport report;
  report.readout = options.readout;
  report.undecided_as = options.undecided_as;
  const std::vector<Group> groups = group_rows(rows, report.metrics, report.quantiles);
  validate(rows, groups);
  report.method = rows.front().method;
  report.test = rows.front().test;

  for (const auto* r : groups.front().rows)
    report.videos[r->video_class]++;
  const std::optional<double> chosen = detection_quantile(options, report.quantiles);
  if (!chosen) {
    std::string have;
    for (double q : report.quantiles)
      have += (have.empty() ? "" : ", ") + fmt::format("{}", q);
    throw DataError("per-video results: detection-time table at q=" +
                    fmt::format("{}", *options.detection_quantile) +
                    " requested, but only q = " + have + " were evaluated");
  }
  const double detection_q = *chosen;

  for (double q : report.quantiles) {
    AccuracyTable accuracy{q, {}};
    CoverageTable coverage{q, {}};
    for (const auto& g : groups) {
      if (!same_quantile(g.quantile, q)) continue;
      accuracy.rows.push_back(accuracy_row(g, options.readout));
      coverage.rows.push_back(coverage_row(g));
      if (same_quantile(q, detection_q)) report.detection.rows.push_back(detection_row(g));
      if (q == report.quantiles.front()) report.auroc.push_back(auroc_row(g));
    }
    report.accuracy.push_back(std::move(accuracy));
    report.coverage.push_back(std::move(coverage));
  }
  report.detection.quantile = detection_q;
  for (const auto& metric : report.metrics) {
    std::vector<const Group*> of_metric;
    for (const auto& g : groups) {
      if (g.metric == metric) of_metric.push_back(&g);
    }
    report.thresholds.push_back(threshold_row(of_metric));
  }
  return report;
}

}  // namespace wmfc

// per_video.csv and frame_scores.csv (declared in eval/report.h; formats in docs/calibration.md).
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/csv.h"
#include "eval/report.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// Columns of format version 2, in file order.
const std::vector<std::string> kPerVideoColumns = {"id",
                                                   "class",
                                                   "scenario",
                                                   "fps",
                                                   "onset_s",
                                                   "metric",
                                                   "quantile",
                                                   "method",
                                                   "test",
                                                   "pairs",
                                                   "n_success",
                                                   "n_failure",
                                                   "eta_success",
                                                   "eta_failure",
                                                   "eta_low_success",
                                                   "eta_low_failure",
                                                   "eta_conformal_success",
                                                   "eta_conformal_failure",
                                                   "eta_conformal_low_success",
                                                   "eta_conformal_low_failure",
                                                   "score_success",
                                                   "score_failure",
                                                   "min_success",
                                                   "min_failure",
                                                   "p_success",
                                                   "p_failure",
                                                   "t_success_s",
                                                   "t_failure_s",
                                                   "k_hat_s",
                                                   "k_hat_frame",
                                                   "decision_at_detection",
                                                   "decision_at_end",
                                                   "undecided"};

// The columns version 1 lacked: a one-sided test under one rule, no minima.
const std::set<std::string> kSinceVersion2 = {"test",
                                              "eta_low_success",
                                              "eta_low_failure",
                                              "eta_conformal_success",
                                              "eta_conformal_failure",
                                              "eta_conformal_low_success",
                                              "eta_conformal_low_failure",
                                              "min_success",
                                              "min_failure"};

VideoClass class_field(const CsvDocument& doc, std::size_t row, std::size_t col) {
  const auto c = parse_video_class(doc.rows[row][col]);
  if (!c) doc.fail(row, col, "expected success|failure|ood, got '" + doc.rows[row][col] + "'");
  return *c;
}

}  // namespace

void write_per_video_csv(const fs::path& file, const std::vector<PerVideoRow>& rows) {
  std::string out =
      csv_header_comment("per_video", kPerVideoFormatVersion) + csv_row(kPerVideoColumns);
  for (const auto& r : rows) {
    out += csv_row({r.id,
                    to_string(r.video_class),
                    r.scenario,
                    csv_number(r.fps),
                    csv_number(r.onset_s),
                    r.metric,
                    csv_number(r.quantile),
                    to_string(r.method),
                    to_string(r.test),
                    csv_integer(r.pairs),
                    csv_integer(r.n_success),
                    csv_integer(r.n_failure),
                    csv_number(r.eta_success),
                    csv_number(r.eta_failure),
                    csv_number(r.eta_low_success),
                    csv_number(r.eta_low_failure),
                    csv_number(r.eta_conformal_success),
                    csv_number(r.eta_conformal_failure),
                    csv_number(r.eta_conformal_low_success),
                    csv_number(r.eta_conformal_low_failure),
                    csv_number(r.score_success),
                    csv_number(r.score_failure),
                    csv_number(r.min_success),
                    csv_number(r.min_failure),
                    csv_number(r.p_success),
                    csv_number(r.p_failure),
                    csv_number(r.t_success_s),
                    csv_number(r.t_failure_s),
                    csv_number(r.k_hat_s),
                    csv_integer(r.k_hat_frame),
                    to_string(r.decision_at_detection),
                    to_string(r.decision_at_end),
                    r.undecided ? "1" : "0"});
  }
  atomic_write_text(file, out);
}

std::vector<PerVideoRow> read_per_video_csv(const fs::path& file) {
  const CsvDocument doc = read_csv(file, "per_video", kPerVideoFormatVersion);
  const bool v1 = doc.format_version == 1;
  std::map<std::string, std::size_t> col;
  for (const auto& name : kPerVideoColumns) {
    if (!(v1 && kSinceVersion2.count(name))) col[name] = doc.column(name);
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  std::vector<PerVideoRow> rows;
  for (std::size_t i = 0; i < doc.rows.size(); ++i) {
    const auto& f = doc.rows[i];
    const auto text = [&](const char* name) -> const std::string& { return f[col.at(name)]; };
    const auto number = [&](const char* name) { return doc.number(i, col.at(name)); };
    const auto integer = [&](const char* name) { return doc.integer(i, col.at(name)); };
    // A version-2 number, or `fallback` for a version-1 file.
    const auto since_v2 = [&](const char* name, double fallback) {
      return v1 ? fallback : number(name);
    };
    const auto fail = [&](const char* name, const std::string& expected) {
      doc.fail(i, col.at(name), "expected " + expected + ", got '" + text(name) + "'");
    };
    PerVideoRow r;
    r.id = text("id");
    r.video_class = class_field(doc, i, col.at("class"));
    r.scenario = text("scenario");
    r.fps = number("fps");
    r.onset_s = number("onset_s");
    r.metric = text("metric");
    r.quantile = number("quantile");
    const auto method = parse_quantile_method(text("method"));
    if (!method) fail("method", "conformal|empirical");
    r.method = *method;
    if (!v1) {
      const auto test = parse_score_test(text("test"));
      if (!test) fail("test", "one_sided|two_sided");
      r.test = *test;
    }
    r.pairs = integer("pairs");
    r.n_success = integer("n_success");
    r.n_failure = integer("n_failure");
    r.eta_success = number("eta_success");
    r.eta_failure = number("eta_failure");
    r.eta_low_success = since_v2("eta_low_success", -kInf);
    r.eta_low_failure = since_v2("eta_low_failure", -kInf);
    // Version 1 recorded one rule: its thresholds are the conformal ones only under that rule.
    const bool conformal = r.method == QuantileMethod::kConformal;
    r.eta_conformal_success =
        since_v2("eta_conformal_success", conformal ? r.eta_success : kUnknown);
    r.eta_conformal_failure =
        since_v2("eta_conformal_failure", conformal ? r.eta_failure : kUnknown);
    r.eta_conformal_low_success = since_v2("eta_conformal_low_success", -kInf);
    r.eta_conformal_low_failure = since_v2("eta_conformal_low_failure", -kInf);
    r.score_success = number("score_success");
    r.score_failure = number("score_failure");
    r.min_success = since_v2("min_success", kUnknown);
    r.min_failure = since_v2("min_failure", kUnknown);
    r.p_success = number("p_success");
    r.p_failure = number("p_failure");
    r.t_success_s = number("t_success_s");
    r.t_failure_s = number("t_failure_s");
    r.k_hat_s = number("k_hat_s");
    r.k_hat_frame = integer("k_hat_frame");
    r.decision_at_detection = class_field(doc, i, col.at("decision_at_detection"));
    r.decision_at_end = class_field(doc, i, col.at("decision_at_end"));
    if (text("undecided") != "0" && text("undecided") != "1") fail("undecided", "0 or 1");
    r.undecided = text("undecided") == "1";
    for (double v : {r.eta_success, r.eta_failure, r.score_success, r.score_failure}) {
      if (std::isnan(v)) {
        throw DataError(file.string() + ":" + std::to_string(doc.lines[i]) +
                        ": thresholds and scores must be numbers (inf allowed for thresholds)");
      }
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

EvalReport tables_from_per_video_csv(const fs::path& file, const TableOptions& options) {
  try {
    return build_report(read_per_video_csv(file), options);
  } catch (const DataError& e) {
    const std::string what = e.what();
    if (what.rfind(file.string(), 0) == 0) throw;
    throw DataError(file.string() + ": " + what);
  }
}

void append_frame_scores(std::vector<FrameScoreRow>& rows, const ManifestEntry& video,
                         const std::string& metric, VideoClass model,
                         const std::vector<double>& pair_scores, const PairTiming& timing) {
  for (std::size_t t = 0; t < pair_scores.size(); ++t) {
    const auto pair = static_cast<std::int64_t>(t);
    rows.push_back({video.id, video.video_class, metric, model, pair, timing.frame_of_pair(pair),
                    timing.seconds_of_pair(pair), pair_scores[t]});
  }
}

void write_frame_scores_csv(const fs::path& file, const std::vector<FrameScoreRow>& rows) {
  std::string out = csv_header_comment("frame_scores", kFrameScoresFormatVersion) +
                    csv_row({"id", "class", "metric", "model", "pair", "frame", "time_s", "score"});
  for (const auto& r : rows) {
    out +=
        csv_row({r.id, to_string(r.video_class), r.metric, to_string(r.model), csv_integer(r.pair),
                 csv_integer(r.frame), csv_number(r.seconds), csv_number(r.score)});
  }
  atomic_write_text(file, out);
}

}  // namespace wmfc

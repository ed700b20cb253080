// per_video.csv and frame_scores.csv (declared in eval/report.h; formats in docs/calibration.md).
#include <cmath>
#include <limits>

#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/csv.h"
#include "eval/report.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// Columns of format version 2, in file order. Version 1 lacked the ones marked below.
const std::vector<std::string> kPerVideoColumns = {"id",
                                                   "class",
                                                   "scenario",
                                                   "fps",
                                                   "onset_s",
                                                   "metric",
                                                   "quantile",
                                                   "method",
                                                   "pairs",
                                                   "n_success",
                                                   "n_failure",
                                                   "eta_success",
                                                   "eta_failure",
                                                   "eta_conformal_success",  // version 2
                                                   "eta_conformal_failure",  // version 2
                                                   "score_success",
                                                   "score_failure",
                                                   "p_success",
                                                   "p_failure",
                                                   "t_success_s",
                                                   "t_failure_s",
                                                   "k_hat_s",
                                                   "k_hat_frame",
                                                   "decision_at_detection",
                                                   "decision_at_end",
                                                   "undecided"};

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
                    csv_integer(r.pairs),
                    csv_integer(r.n_success),
                    csv_integer(r.n_failure),
                    csv_number(r.eta_success),
                    csv_number(r.eta_failure),
                    csv_number(r.eta_conformal_success),
                    csv_number(r.eta_conformal_failure),
                    csv_number(r.score_success),
                    csv_number(r.score_failure),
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
  // A column of this version (-1: absent from a version-1 file).
  const auto column = [&](const std::string& name) -> std::ptrdiff_t {
    if (v1 && (name == "eta_conformal_success" || name == "eta_conformal_failure")) return -1;
    return static_cast<std::ptrdiff_t>(doc.column(name));
  };
  std::vector<std::ptrdiff_t> col;
  for (const auto& name : kPerVideoColumns)
    col.push_back(column(name));
  std::vector<PerVideoRow> rows;
  for (std::size_t i = 0; i < doc.rows.size(); ++i) {
    const auto& f = doc.rows[i];
    std::size_t c = 0;
    const auto at = [&]() { return static_cast<std::size_t>(col[c++]); };
    const auto number = [&]() { return doc.number(i, at()); };
    const auto integer = [&]() { return doc.integer(i, at()); };
    const auto absent = [&]() { return col[c] < 0 ? (++c, true) : false; };
    PerVideoRow r;
    r.id = f[at()];
    r.video_class = class_field(doc, i, at());
    r.scenario = f[at()];
    r.fps = number();
    r.onset_s = number();
    r.metric = f[at()];
    r.quantile = number();
    const std::size_t method_col = at();
    const auto method = parse_quantile_method(f[method_col]);
    if (!method) {
      doc.fail(i, method_col, "expected conformal|empirical, got '" + f[method_col] + "'");
    }
    r.method = *method;
    r.pairs = integer();
    r.n_success = integer();
    r.n_failure = integer();
    r.eta_success = number();
    r.eta_failure = number();
    // Version 1 recorded one rule: its thresholds are the conformal ones only under that rule.
    const double unknown = std::numeric_limits<double>::quiet_NaN();
    const bool conformal = r.method == QuantileMethod::kConformal;
    r.eta_conformal_success = absent() ? (conformal ? r.eta_success : unknown) : number();
    r.eta_conformal_failure = absent() ? (conformal ? r.eta_failure : unknown) : number();
    r.score_success = number();
    r.score_failure = number();
    r.p_success = number();
    r.p_failure = number();
    r.t_success_s = number();
    r.t_failure_s = number();
    r.k_hat_s = number();
    r.k_hat_frame = integer();
    r.decision_at_detection = class_field(doc, i, at());
    r.decision_at_end = class_field(doc, i, at());
    const std::size_t undecided_col = at();
    const std::string& undecided = f[undecided_col];
    if (undecided != "0" && undecided != "1")
      doc.fail(i, undecided_col, "expected 0 or 1, got '" + undecided + "'");
    r.undecided = undecided == "1";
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

// per_video.csv and frame_scores.csv (declared in eval/report.h; formats in docs/calibration.md).
#include <cmath>
#include <limits>
#include <optional>
#include <variant>

#include "core/artifacts.h"
#include "core/errors.h"
#include "eval/csv.h"
#include "eval/report.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// One column of per_video.csv: its name and the field of PerVideoRow it holds. This table is the
// file's only list of columns: the writer, the reader and the header all walk it.
using Field =
    std::variant<std::string PerVideoRow::*, double PerVideoRow::*, std::int64_t PerVideoRow::*,
                 bool PerVideoRow::*, VideoClass PerVideoRow::*, QuantileMethod PerVideoRow::*,
                 ScoreTest PerVideoRow::*>;
struct Column {
  const char* name;
  Field field;
  bool since_version_2 = false;  // version 1 (one-sided, one rule, no minima) lacked it
};

const std::vector<Column>& per_video_columns() {
  using R = PerVideoRow;
  static const std::vector<Column> columns = {
      {"id", &R::id},
      {"class", &R::video_class},
      {"scenario", &R::scenario},
      {"fps", &R::fps},
      {"onset_s", &R::onset_s},
      {"metric", &R::metric},
      {"quantile", &R::quantile},
      {"method", &R::method},
      {"test", &R::test, true},
      {"pairs", &R::pairs},
      {"n_success", &R::n_success},
      {"n_failure", &R::n_failure},
      {"eta_success", &R::eta_success},
      {"eta_failure", &R::eta_failure},
      {"eta_low_success", &R::eta_low_success, true},
      {"eta_low_failure", &R::eta_low_failure, true},
      {"eta_conformal_success", &R::eta_conformal_success, true},
      {"eta_conformal_failure", &R::eta_conformal_failure, true},
      {"eta_conformal_low_success", &R::eta_conformal_low_success, true},
      {"eta_conformal_low_failure", &R::eta_conformal_low_failure, true},
      {"score_success", &R::score_success},
      {"score_failure", &R::score_failure},
      {"min_success", &R::min_success, true},
      {"min_failure", &R::min_failure, true},
      {"p_success", &R::p_success},
      {"p_failure", &R::p_failure},
      {"t_success_s", &R::t_success_s},
      {"t_failure_s", &R::t_failure_s},
      {"k_hat_s", &R::k_hat_s},
      {"k_hat_frame", &R::k_hat_frame},
      {"decision_at_detection", &R::decision_at_detection},
      {"decision_at_end", &R::decision_at_end},
      {"undecided", &R::undecided},
  };
  return columns;
}

template <typename... Fs>
struct Overloaded : Fs... {
  using Fs::operator()...;
};
template <typename... Fs>
Overloaded(Fs...) -> Overloaded<Fs...>;

std::string field_text(const PerVideoRow& r, const Field& field) {
  using R = PerVideoRow;
  return std::visit(Overloaded{[&](std::string R::*f) { return r.*f; },
                               [&](double R::*f) { return csv_number(r.*f); },
                               [&](std::int64_t R::*f) { return csv_integer(r.*f); },
                               [&](bool R::*f) { return std::string(r.*f ? "1" : "0"); },
                               [&](auto f) { return std::string(to_string(r.*f)); }},
                    field);
}

// Parses `doc`'s field (row, col) into the row's member; DataError naming file, line and column.
void read_field(PerVideoRow& r, const Field& field, const CsvDocument& doc, std::size_t row,
                std::size_t col) {
  using R = PerVideoRow;
  const std::string& text = doc.rows[row][col];
  const auto parsed = [&](auto value, const char* expected) {
    if (!value) doc.fail(row, col, std::string("expected ") + expected + ", got '" + text + "'");
    return *value;
  };
  std::visit(
      Overloaded{
          [&](std::string R::*f) { r.*f = text; },
          [&](double R::*f) { r.*f = doc.number(row, col); },
          [&](std::int64_t R::*f) { r.*f = doc.integer(row, col); },
          [&](bool R::*f) {
            r.*f = parsed(text == "1"   ? std::optional<bool>(true)
                          : text == "0" ? std::optional<bool>(false)
                                        : std::nullopt,
                          "0 or 1");
          },
          [&](VideoClass R::*f) { r.*f = parsed(parse_video_class(text), "success|failure|ood"); },
          [&](QuantileMethod R::*f) {
            r.*f = parsed(parse_quantile_method(text), "conformal|empirical");
          },
          [&](ScoreTest R::*f) { r.*f = parsed(parse_score_test(text), "one_sided|two_sided"); }},
      field);
}

// What a version-1 row means for the columns it lacks: a one-sided test (no lower thresholds),
// minima not recorded, and conformal thresholds only where its one rule was the conformal one.
void version_1_defaults(PerVideoRow& r) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  const bool conformal = r.method == QuantileMethod::kConformal;
  r.test = ScoreTest::kOneSided;
  r.eta_low_success = r.eta_low_failure = -kInf;
  r.eta_conformal_success = conformal ? r.eta_success : kUnknown;
  r.eta_conformal_failure = conformal ? r.eta_failure : kUnknown;
  r.eta_conformal_low_success = r.eta_conformal_low_failure = -kInf;
  r.min_success = r.min_failure = kUnknown;
}

}  // namespace

void write_per_video_csv(const fs::path& file, const std::vector<PerVideoRow>& rows) {
  std::vector<std::string> header;
  for (const Column& c : per_video_columns())
    header.push_back(c.name);
  std::string out = csv_header_comment("per_video", kPerVideoFormatVersion) + csv_row(header);
  std::vector<std::string> fields;
  for (const auto& r : rows) {
    fields.clear();
    for (const Column& c : per_video_columns())
      fields.push_back(field_text(r, c.field));
    out += csv_row(fields);
  }
  atomic_write_text(file, out);
}

std::vector<PerVideoRow> read_per_video_csv(const fs::path& file) {
  const CsvDocument doc = read_csv(file, "per_video", kPerVideoFormatVersion);
  const bool v1 = doc.format_version == 1;
  std::vector<std::pair<const Column*, std::size_t>> present;  // column, index in the file
  for (const Column& c : per_video_columns()) {
    if (!(v1 && c.since_version_2)) present.emplace_back(&c, doc.column(c.name));
  }
  std::vector<PerVideoRow> rows;
  for (std::size_t i = 0; i < doc.rows.size(); ++i) {
    PerVideoRow r;
    for (const auto& [column, index] : present)
      read_field(r, column->field, doc, i, index);
    if (v1) version_1_defaults(r);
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

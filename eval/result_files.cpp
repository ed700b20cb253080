// per_video.csv and frame_scores.csv (declared in eval/report.h; formats in docs/calibration.md).
#include <cmath>
#include <limits>
#include <optional>
#include <variant>

#include "core/artifacts.h"
#include "core/classes.h"
#include "core/errors.h"
#include "eval/csv.h"
#include "eval/report.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// per_video.csv's columns: one per shared field of PerVideoRow, then one per field of ClassRow and
// model class, "<field>_<class>" (class_key). These two tables are the file's only list of
// columns: the writer, the reader and the header all walk them.
using Field =
    std::variant<std::string PerVideoRow::*, double PerVideoRow::*, std::int64_t PerVideoRow::*,
                 bool PerVideoRow::*, VideoClass PerVideoRow::*, QuantileMethod PerVideoRow::*,
                 ScoreTest PerVideoRow::*>;
struct Column {
  const char* name;
  Field field;
  bool since_version_2 = false;  // version 1 (one-sided, one rule, no minima) lacked it
};

using ClassField = std::variant<double ClassRow::*, std::int64_t ClassRow::*>;
struct ClassColumn {
  const char* name;  // the field; the column is class_key(name, c)
  ClassField field;
  bool since_version_2 = false;
  // Versions 1 and 2 named the column "<before_3>_<class>_s" (firing times: t_success_s).
  const char* before_3 = nullptr;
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
      {"k_hat_s", &R::k_hat_s},
      {"k_hat_frame", &R::k_hat_frame},
      {"decision_at_detection", &R::decision_at_detection},
      {"decision_at_end", &R::decision_at_end},
      {"undecided", &R::undecided},
  };
  return columns;
}

const std::vector<ClassColumn>& per_video_class_columns() {
  using C = ClassRow;
  static const std::vector<ClassColumn> columns = {
      {"n", &C::n},
      {"eta", &C::eta},
      {"eta_low", &C::eta_low, true},
      {"eta_conformal", &C::eta_conformal, true},
      {"eta_conformal_low", &C::eta_conformal_low, true},
      {"score", &C::score},
      {"min", &C::min, true},
      {"p", &C::p},
      {"fired_s", &C::fired_s, false, "t"},
  };
  return columns;
}

// The name of class c's column in a file of `version`.
std::string column_name(const ClassColumn& column, VideoClass c, int version) {
  if (version < 3 && column.before_3)
    return std::string(column.before_3) + "_" + to_string(c) + "_s";
  return class_key(column.name, c);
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
  for (auto [c, cr] : r.classes) {
    cr.eta_low = -kInf;
    cr.eta_conformal = conformal ? cr.eta : kUnknown;
    cr.eta_conformal_low = -kInf;
    cr.min = kUnknown;
  }
}

}  // namespace

void write_per_video_csv(const fs::path& file, const std::vector<PerVideoRow>& rows) {
  std::vector<std::string> header;
  for (const Column& column : per_video_columns())
    header.push_back(column.name);
  for (const ClassColumn& column : per_video_class_columns()) {
    for (VideoClass c : kModelClasses)
      header.push_back(column_name(column, c, kPerVideoFormatVersion));
  }
  std::string out = csv_header_comment("per_video", kPerVideoFormatVersion) + csv_row(header);
  std::vector<std::string> fields;
  for (const auto& r : rows) {
    fields.clear();
    for (const Column& column : per_video_columns())
      fields.push_back(field_text(r, column.field));
    for (const ClassColumn& column : per_video_class_columns()) {
      for (VideoClass c : kModelClasses) {
        fields.push_back(std::visit(
            Overloaded{[&](double ClassRow::*f) { return csv_number(r.classes[c].*f); },
                       [&](std::int64_t ClassRow::*f) { return csv_integer(r.classes[c].*f); }},
            column.field));
      }
    }
    out += csv_row(fields);
  }
  atomic_write_text(file, out);
}

std::vector<PerVideoRow> read_per_video_csv(const fs::path& file) {
  const CsvDocument doc = read_csv(file, "per_video", kPerVideoFormatVersion);
  const bool v1 = doc.format_version == 1;
  std::vector<std::pair<const Column*, std::size_t>> present;  // column, index in the file
  for (const Column& column : per_video_columns()) {
    if (!(v1 && column.since_version_2)) present.emplace_back(&column, doc.column(column.name));
  }
  struct PresentClassColumn {
    const ClassColumn* column;
    VideoClass c;
    std::size_t index;  // in the file
  };
  std::vector<PresentClassColumn> present_per_class;
  for (const ClassColumn& column : per_video_class_columns()) {
    if (v1 && column.since_version_2) continue;
    for (VideoClass c : kModelClasses) {
      present_per_class.push_back(
          {&column, c, doc.column(column_name(column, c, doc.format_version))});
    }
  }
  std::vector<PerVideoRow> rows;
  for (std::size_t i = 0; i < doc.rows.size(); ++i) {
    PerVideoRow r;
    for (const auto& [column, index] : present)
      read_field(r, column->field, doc, i, index);
    for (const auto& [column, c, index] : present_per_class) {
      ClassRow& cr = r.classes[c];
      std::visit(Overloaded{[&](double ClassRow::*f) { cr.*f = doc.number(i, index); },
                            [&](std::int64_t ClassRow::*f) { cr.*f = doc.integer(i, index); }},
                 column->field);
    }
    if (v1) version_1_defaults(r);
    for (const auto& [c, cr] : r.classes) {
      if (std::isnan(cr.eta) || std::isnan(cr.score)) {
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

std::vector<FrameScoreRow> read_frame_scores_csv(const fs::path& file) {
  const CsvDocument doc = read_csv(file, "frame_scores", kFrameScoresFormatVersion);
  const std::size_t id = doc.column("id"), video_class = doc.column("class"),
                    metric = doc.column("metric"), model = doc.column("model"),
                    pair = doc.column("pair"), frame = doc.column("frame"),
                    seconds = doc.column("time_s"), score = doc.column("score");
  const auto class_of = [&](std::size_t row, std::size_t col) {
    const auto c = parse_video_class(doc.rows[row][col]);
    if (!c) doc.fail(row, col, "expected success|failure|ood, got '" + doc.rows[row][col] + "'");
    return *c;
  };
  std::vector<FrameScoreRow> rows;
  rows.reserve(doc.rows.size());
  for (std::size_t i = 0; i < doc.rows.size(); ++i) {
    rows.push_back({doc.rows[i][id], class_of(i, video_class), doc.rows[i][metric],
                    class_of(i, model), doc.integer(i, pair), doc.integer(i, frame),
                    doc.number(i, seconds), doc.number(i, score)});
  }
  return rows;
}

}  // namespace wmfc

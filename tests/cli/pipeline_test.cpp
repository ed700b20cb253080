// End to end at micro scale: synth → tokenizer train → encode → train (with --resume) →
// calibrate → eval, through the `wmfc` binary exactly as a user runs it; then encode → train →
// calibrate → eval with the cosmos backend.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/runtime.h"
#include "tests/cli/run_wmfc.h"
#include "tests/core/test_util.h"

namespace fs = std::filesystem;
using wmfc::test::run_wmfc;
using wmfc::test::TempDir;

namespace {

std::string read(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_lines(const fs::path& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);)
    ++n;
  return n;
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream s(line);
  for (std::string field; std::getline(s, field, ',');)
    fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

// A wmfc CSV file (comment line skipped) as rows of column → text.
std::vector<std::map<std::string, std::string>> read_csv_rows(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto fields = split_csv_line(line);
    if (header.empty()) {
      header = fields;
      continue;
    }
    EXPECT_EQ(fields.size(), header.size()) << file << ": " << line;
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < fields.size(); ++i)
      row[header[i]] = fields[i];
    rows.push_back(row);
  }
  return rows;
}

double number(const std::string& text) {
  return text == "inf" ? std::numeric_limits<double>::infinity() : std::stod(text);
}

// The hybrid decision of the paper (DESIGN §4), recomputed from a per_video.csv row.
std::string expected_decision(const std::map<std::string, std::string>& r) {
  const bool ds = number(r.at("score_success")) > number(r.at("eta_success"));
  const bool df = number(r.at("score_failure")) > number(r.at("eta_failure"));
  if (ds && df) return "ood";
  if (ds) return "failure";
  if (df) return "success";
  return number(r.at("p_failure")) > number(r.at("p_success")) ? "failure" : "success";
}

// `wmfc synth` of the micro data set into `data`.
wmfc::test::CommandResult synth_micro(const std::string& experiments, const fs::path& data) {
  return run_wmfc("--quiet synth --config " + experiments + "/synth.yaml --scale micro --out " +
                  data.string());
}

}  // namespace

TEST(Pipeline, MicroScaleSynthTokenizerEncodeTrainResume) {
  TempDir dir;
  const std::string experiments = std::string(WMFC_SOURCE_DIR) + "/experiments";
  const fs::path data = dir.path / "data";
  auto r = synth_micro(experiments, data);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(data / "manifest.yaml"));
  r = run_wmfc("manifest check " + (data / "manifest.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;

  // A small tokenizer keeps the test in seconds; the defaults are exercised by reproduce.sh.
  const std::string sets =
      " --set data.manifest=" + (data / "manifest.yaml").string() +
      " --set cache.dir=" + (dir.path / "cache").string() +
      " --set tokenizer.checkpoint=" + (dir.path / "tok/tokenizer.pt").string() +
      " --set tokenizer.native.widths=[16,24,32] --set data.trim_frames=0" +
      " --set data.resolution=[128,64]";
  r = run_wmfc("--quiet tokenizer train -c " + experiments + "/tokenizer.yaml" + sets +
               " --set train.epochs=1 --set train.out=" + (dir.path / "tok").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir.path / "tok/tokenizer.pt"));
  EXPECT_NE(r.output.find("PSNR"), std::string::npos) << r.output;

  r = run_wmfc("--quiet encode -c " + experiments + "/common.yaml" + sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 hits"), std::string::npos) << r.output;
  r = run_wmfc("--quiet encode -c " + experiments + "/common.yaml" + sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 misses, 0 rebuilt"), std::string::npos) << r.output;

  const std::string out = (dir.path / "success").string();
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.epochs=1 --set train.out=" + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"best.pt", "last.pt", "metrics.csv", "metrics.jsonl",
                           "config.resolved.yaml", "train.log", "predictors.json"}) {
    EXPECT_TRUE(fs::exists(dir.path / "success" / name)) << name;
  }
  EXPECT_EQ(count_lines(dir.path / "success/metrics.csv"), 2);
  // The predictor report covers the validation pairs of both classes, and is printed.
  EXPECT_NE(r.output.find("| failure ("), std::string::npos) << r.output;
  const std::string predictors = read(dir.path / "success/predictors.json");
  EXPECT_NE(predictors.find("\"wmfc-predictors\""), std::string::npos) << predictors;
  EXPECT_NE(predictors.find("\"data\": \"failure\""), std::string::npos) << predictors;
  r = run_wmfc("--quiet predictors -c " + experiments + "/success.yaml" + sets +
               " --split calib --set train.out=" + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir.path / "success/predictors_calib.json"));

  // A second run into the same folder is refused; --resume with more epochs continues it.
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.out=" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("already holds a run"), std::string::npos) << r.output;
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.epochs=2 --resume --set train.out=" + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(count_lines(dir.path / "success/metrics.csv"), 3);
  // --resume with another config is refused, naming the key.
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.lr=0.5 --resume --set train.out=" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("train.lr: 0.001 → 0.5"), std::string::npos) << r.output;

  // --resume auto: one command line for the first start and every restart. A folder with no
  // last.pt starts fresh (its train.log says so); one with last.pt continues it.
  const fs::path auto_out = dir.path / "auto";
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.epochs=1 --resume auto --set train.out=" + auto_out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(count_lines(auto_out / "metrics.csv"), 2);
  EXPECT_NE(read(auto_out / "train.log").find("--resume auto: nothing to resume in"),
            std::string::npos);
  r = run_wmfc("--quiet train -c " + experiments + "/success.yaml" + sets +
               " --set train.epochs=2 --resume auto --set train.out=" + auto_out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(count_lines(auto_out / "metrics.csv"), 3);
  EXPECT_NE(read(auto_out / "train.log").find("exists, continuing that run"), std::string::npos);
  // Same seed and data as the run resumed with a bare --resume above: the same losses.
  const auto auto_rows = read_csv_rows(auto_out / "metrics.csv");
  const auto resumed_rows = read_csv_rows(dir.path / "success/metrics.csv");
  ASSERT_EQ(auto_rows.size(), 2u);
  ASSERT_EQ(resumed_rows.size(), 2u);
  for (std::size_t i = 0; i < auto_rows.size(); ++i) {
    EXPECT_EQ(auto_rows[i].at("train_loss"), resumed_rows[i].at("train_loss")) << i;
    EXPECT_EQ(auto_rows[i].at("val_loss"), resumed_rows[i].at("val_loss")) << i;
  }

  // The failure model trains from its own config.
  r = run_wmfc("--quiet train -c " + experiments + "/failure.yaml" + sets +
               " --set train.epochs=1 --set train.out=" + (dir.path / "failure").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(read(dir.path / "failure/config.resolved.yaml").find("class: failure"),
            std::string::npos);

  // Calibration bands from both models, then the test split through the hybrid decision.
  const std::string eval_sets =
      sets + " --set calibration.success_run=" + out +
      " --set calibration.failure_run=" + (dir.path / "failure").string() +
      " --set calibration.bands=" + (dir.path / "bands.json").string() +
      " --set eval.out=" + (dir.path / "eval").string();
  r = run_wmfc("--quiet calibrate -c " + experiments + "/paper.yaml" + eval_sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir.path / "bands.json"));
  EXPECT_NE(r.output.find("| Latent pred. error | success | 1 |"), std::string::npos) << r.output;
  r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
               " --quantile 0.9 0.95 1.0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* stem : {"accuracy", "detection_times", "auroc", "coverage"}) {
    for (const char* ext : {".md", ".tex", ".csv", ".json"}) {
      EXPECT_TRUE(fs::exists(dir.path / "eval" / (std::string(stem) + ext))) << stem << ext;
    }
  }
  EXPECT_NE(r.output.find(read(dir.path / "eval/accuracy.md")), std::string::npos) << r.output;

  // Every decision follows the rule, and the accuracy table is what per_video.csv implies:
  // micro scale has one test video per class, 11 metrics, 3 quantiles.
  const auto videos = read_csv_rows(dir.path / "eval/per_video.csv");
  ASSERT_EQ(videos.size(), 3u * 11u * 3u);
  std::map<std::pair<std::string, std::string>, std::map<std::string, int>> hits;
  for (const auto& v : videos) {
    EXPECT_EQ(v.at("decision_at_end"), expected_decision(v)) << v.at("id") << " " << v.at("metric");
    auto& h = hits[{v.at("quantile"), v.at("metric")}];
    h["succ"] += v.at("class") == "success" && v.at("decision_at_end") == "success";
    h["fail"] += v.at("class") == "failure" && v.at("decision_at_end") == "failure";
    h["ood"] += v.at("class") == "ood" && v.at("decision_at_end") == "ood";
    h["ood_succ"] +=
        v.at("class") == "ood" && number(v.at("score_success")) > number(v.at("eta_success"));
  }
  const auto accuracy = read_csv_rows(dir.path / "eval/accuracy.csv");
  ASSERT_EQ(accuracy.size(), 11u * 3u);
  for (const auto& a : accuracy) {
    const auto& h = hits.at({a.at("quantile"), a.at("metric")});
    EXPECT_EQ(std::stoi(a.at("succ_total_hits")), h.at("succ")) << a.at("metric");
    EXPECT_EQ(std::stoi(a.at("fail_total_hits")), h.at("fail")) << a.at("metric");
    EXPECT_EQ(std::stoi(a.at("ood_total_hits")), h.at("ood")) << a.at("metric");
    EXPECT_EQ(std::stoi(a.at("ood_succ_hits")), h.at("ood_succ")) << a.at("metric");
    EXPECT_DOUBLE_EQ(std::stod(a.at("succ_total")), 100.0 * h.at("succ"));
    EXPECT_EQ(a.at("videos"), "3");
  }

  // verdict.json: the default detector's (latent_pred_error) accuracies at the lowest level, as
  // accuracy.csv has them, with the baseline's beside them and no ceiling.
  {
    const auto verdict = nlohmann::json::parse(read(dir.path / "eval/verdict.json"));
    EXPECT_EQ(verdict["detector"], "latent_pred_error");
    EXPECT_EQ(verdict["quantile"], 0.9);
    EXPECT_EQ(verdict["band"], "constant");
    EXPECT_TRUE(verdict["ceiling"].is_null());
    for (const auto& a : accuracy) {
      if (a.at("quantile") != "0.9" && a.at("quantile") != "0.90") continue;
      const auto& v = a.at("metric") == "latent_pred_error" ? verdict
                      : a.at("metric") == "frame_stats"     ? verdict["baseline"]
                                                            : nlohmann::json();
      if (v.is_null()) continue;
      EXPECT_NEAR(v["succ_total"].get<double>(), number(a.at("succ_total")), 1e-3)
          << a.at("metric");
      EXPECT_NEAR(v["fail_total"].get<double>(), number(a.at("fail_total")), 1e-3)
          << a.at("metric");
      EXPECT_NEAR(v["ood_total"].get<double>(), number(a.at("ood_total")), 1e-3) << a.at("metric");
    }
  }
  r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
               " --set eval.detector=no_such_metric");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("eval.detector: unknown metric 'no_such_metric'"), std::string::npos)
      << r.output;

  // Combinations of scores (eval.combinations) are rows beside the metrics. With one score a
  // combination decides as that metric does under the bands' rule; verdict.json reports a
  // combination named by eval.detector.
  r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
               " --quantile 0.9 0.95 --set eval.out=" + (dir.path / "eval-combined").string() +
               " --set 'eval.combinations=[\"bonferroni(latent_pred_error)\", "
               "\"cauchy(frame_stats + latent_pred_error)\", "
               "\"bonferroni(frame_stats + latent_pred_error)\"]'" +
               " --set 'eval.detector=cauchy(frame_stats + latent_pred_error)'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // With fewer than ten calibration videos per class, Bonferroni of two scores cannot fire at
  // q = 0.9 (2/(n+1) above the level 1/(n+1)): a note, a warning only for the verdict's
  // detector, so --quiet shows none here and one per class when it is the detector.
  const std::string silent = "bonferroni(frame_stats+latent_pred_error) at q = 0.9: its ";
  EXPECT_EQ(r.output.find(silent), std::string::npos) << r.output;
  {
    const auto warned =
        run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
                 " --quantile 0.9 --set eval.out=" + (dir.path / "eval-silent").string() +
                 " --set 'eval.combinations=[\"bonferroni(frame_stats + latent_pred_error)\"]'" +
                 " --set 'eval.detector=bonferroni(frame_stats + latent_pred_error)'");
    ASSERT_EQ(warned.exit_code, 0) << warned.output;
    EXPECT_NE(warned.output.find("warning " + silent + "success detector can never fire"),
              std::string::npos)
        << warned.output;
    EXPECT_NE(warned.output.find("warning " + silent + "failure detector can never fire"),
              std::string::npos)
        << warned.output;
  }
  {
    std::map<std::string, std::map<std::string, std::string>> by_key;  // metric/quantile/id
    for (const auto& v : read_csv_rows(dir.path / "eval-combined/per_video.csv")) {
      by_key[v.at("metric") + "/" + v.at("quantile") + "/" + v.at("id")] = v;
    }
    int combined = 0;
    for (const auto& [key, v] : by_key) {
      if (v.at("metric") != "bonferroni(latent_pred_error)") continue;
      ++combined;
      const auto& paper = by_key.at("latent_pred_error/" + v.at("quantile") + "/" + v.at("id"));
      for (const char* column : {"decision_at_end", "decision_at_detection", "k_hat_frame",
                                 "undecided", "method", "p_success", "p_failure"}) {
        EXPECT_EQ(v.at(column), paper.at(column)) << key << " " << column;
      }
    }
    EXPECT_EQ(combined, 3 * 2);
    const auto verdict = nlohmann::json::parse(read(dir.path / "eval-combined/verdict.json"));
    EXPECT_EQ(verdict["detector"], "cauchy(frame_stats+latent_pred_error)");
    EXPECT_NE(
        read(dir.path / "eval-combined/accuracy.md").find("cauchy(frame_stats+latent_pred_error)"),
        std::string::npos);
  }

  // The score cache (eval.score_cache): the first eval stores each test video's scores, the
  // second decides from them without scoring, and both write what an eval without it writes.
  // A damaged entry is scored again.
  {
    const fs::path score_cache = dir.path / "score-cache";
    const std::string cached =
        " --quantile 0.9 0.95 1.0 --set eval.score_cache=" + score_cache.string() +
        " --set eval.out=";
    r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets + cached +
                 (dir.path / "eval-cached").string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    std::vector<fs::path> entries;
    for (const auto& file : fs::recursive_directory_iterator(score_cache)) {
      if (file.path().extension() == ".scores") entries.push_back(file.path());
    }
    ASSERT_EQ(entries.size(), 3u);
    r = run_wmfc("eval -c " + experiments + "/paper.yaml" + eval_sets + cached +
                 (dir.path / "eval-from-cache").string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("eval: 3 of 3 videos' scores from the score cache"), std::string::npos)
        << r.output;
    std::ofstream(entries.front(), std::ios::binary | std::ios::trunc) << "WMFCSCR\n";
    r = run_wmfc("eval -c " + experiments + "/paper.yaml" + eval_sets + cached +
                 (dir.path / "eval-rescored").string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("eval: 2 of 3 videos' scores from the score cache"), std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find(entries.front().string() + " is corrupt"), std::string::npos)
        << r.output;
    for (const char* folder : {"eval-cached", "eval-from-cache", "eval-rescored"}) {
      for (const char* file : {"per_video.csv", "frame_scores.csv", "verdict.json"}) {
        EXPECT_EQ(read(dir.path / folder / file), read(dir.path / "eval" / file))
            << folder << "/" << file;
      }
    }
  }

  // One video at a time gives the same rows in the same order as two at once (the default on
  // two or more cores); scores (and their running minima) agree to float precision, decisions
  // exactly. Two workers run OpenBLAS at one thread each, one worker at two, which may round the
  // float64 statistics differently in the last bits.
  r = run_wmfc(
      "--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
      " --quantile 0.9 0.95 1.0 --workers 1 --set eval.out=" + (dir.path / "eval-serial").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* file : {"per_video.csv", "frame_scores.csv"}) {
    const auto serial = read_csv_rows(dir.path / "eval-serial" / file);
    const auto parallel = read_csv_rows(dir.path / "eval" / file);
    ASSERT_EQ(serial.size(), parallel.size()) << file;
    for (std::size_t i = 0; i < serial.size(); ++i) {
      for (const auto& [column, text] : serial[i]) {
        const std::string& other = parallel[i].at(column);
        if (column.rfind("score", 0) == 0 || column.rfind("min_", 0) == 0 ||
            column.rfind("p_", 0) == 0) {
          EXPECT_NEAR(number(text), number(other), 1e-5 * std::abs(number(text)) + 1e-9)
              << file << " row " << i << " " << column;
        } else {
          EXPECT_EQ(text, other) << file << " row " << i << " " << column;
        }
      }
    }
  }

  // Functional bands (calibration.band: functional) need at least 2 statistics videos per class:
  // micro scale trains on 1, so the error names the band. With the validation videos counted as
  // training videos (a manifest of the same videos), bands.json holds each band's per-pair
  // profile μ_t, σ_t; frame_scores.csv holds the raw scores of constant bands on the same
  // statistics standardised by it, (s_t − μ_t)/σ_t; a trajectory's score is their maximum, and
  // the decisions follow the rule.
  const fs::path functional = dir.path / "functional";
  fs::create_directories(functional);
  const std::string functional_sets =
      eval_sets + " --set calibration.band=functional" +
      " --set calibration.bands=" + (functional / "bands.json").string() +
      " --set eval.out=" + (functional / "eval").string();
  r = run_wmfc("--quiet calibrate -c " + experiments + "/paper.yaml" + functional_sets);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find(" (train split): a functional band needs the scores of at least 2 "
                          "statistics videos, got 1"),
            std::string::npos)
      << r.output;
  {
    std::string manifest = read(data / "manifest.yaml");
    for (std::size_t at = 0; (at = manifest.find("split: val", at)) != std::string::npos;)
      manifest.replace(at, 10, "split: train");
    std::ofstream(data / "manifest_val_as_train.yaml") << manifest;  // beside its videos
  }
  const std::string functional_data =
      " --set data.manifest=" + (data / "manifest_val_as_train.yaml").string();
  // Bands calibrated with `with`, then the test split evaluated with them.
  const auto calibrate_and_eval = [&](const std::string& with) {
    wmfc::test::CommandResult c =
        run_wmfc("--quiet calibrate -c " + experiments + "/paper.yaml" + with);
    ASSERT_EQ(c.exit_code, 0) << c.output;
    c = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + with +
                 " --quantile 0.9 0.95 1.0");
    ASSERT_EQ(c.exit_code, 0) << c.output;
  };
  calibrate_and_eval(functional_sets + functional_data);
  const std::string constant_sets = eval_sets + functional_data + " --set calibration.bands=" +
                                    (functional / "constant.json").string() +
                                    " --set eval.out=" + (functional / "constant").string();
  calibrate_and_eval(constant_sets);
  const auto bands = nlohmann::json::parse(read(functional / "bands.json"));
  const auto raw = read_csv_rows(functional / "constant/frame_scores.csv");
  const auto standardised = read_csv_rows(functional / "eval/frame_scores.csv");
  ASSERT_EQ(raw.size(), standardised.size());
  std::map<std::string, double> maxima;  // by id, metric, model
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const auto& row = standardised[i];
    ASSERT_EQ(row.at("id"), raw[i].at("id"));
    ASSERT_EQ(row.at("pair"), raw[i].at("pair"));
    const auto& band = bands["models"][row.at("model")]["metrics"][row.at("metric")];
    ASSERT_EQ(band["shape"], "functional") << row.at("metric");
    const auto& mean = band["profile"]["mean"];
    const auto& sd = band["profile"]["sd"];
    ASSERT_GE(mean.size(), 1u);
    const std::size_t t = std::min<std::size_t>(std::stoul(row.at("pair")), mean.size() - 1);
    const double expected =
        (number(raw[i].at("score")) - mean[t].get<double>()) / sd[t].get<double>();
    EXPECT_NEAR(number(row.at("score")), expected, 1e-6 * std::abs(expected) + 1e-9)
        << row.at("id") << " " << row.at("metric") << " pair " << t;
    const std::string key = row.at("id") + " " + row.at("metric") + " " + row.at("model");
    const double s = number(row.at("score"));
    maxima[key] = maxima.count(key) ? std::max(maxima[key], s) : s;
  }
  for (const auto& v : read_csv_rows(functional / "eval/per_video.csv")) {
    EXPECT_EQ(v.at("decision_at_end"), expected_decision(v)) << v.at("id") << " " << v.at("metric");
    for (const char* model : {"success", "failure"}) {
      EXPECT_NEAR(number(v.at(std::string("score_") + model)),
                  maxima.at(v.at("id") + " " + v.at("metric") + " " + model), 1e-9)
          << v.at("id") << " " << v.at("metric");
    }
  }

  // A band window (calibration.band_window): calibrate and eval compare the trailing mean of the
  // last 3 scores, recorded per band, and frame_scores.csv holds those means of the raw scores.
  const std::string windowed_sets =
      eval_sets + functional_data +
      " --set calibration.bands=" + (functional / "windowed.json").string() +
      " --set eval.out=" + (functional / "windowed").string() + " --set calibration.band_window=3";
  calibrate_and_eval(windowed_sets);
  const auto windowed_bands = nlohmann::json::parse(read(functional / "windowed.json"));
  EXPECT_EQ(windowed_bands["models"]["success"]["metrics"]["latent_pred_error"]["window"], 3);
  const auto means = read_csv_rows(functional / "windowed/frame_scores.csv");
  ASSERT_EQ(means.size(), raw.size());
  std::map<std::string, std::vector<double>> recent;  // by id, metric, model: raw scores so far
  for (std::size_t i = 0; i < raw.size(); ++i) {
    std::vector<double>& so_far =
        recent[raw[i].at("id") + " " + raw[i].at("metric") + " " + raw[i].at("model")];
    so_far.push_back(number(raw[i].at("score")));
    const std::size_t n = std::min<std::size_t>(3, so_far.size());
    double sum = 0;
    for (std::size_t k = so_far.size() - n; k < so_far.size(); ++k)
      sum += so_far[k];
    EXPECT_NEAR(number(means[i].at("score")), sum / n, 1e-6 * std::abs(sum / n) + 1e-9)
        << raw[i].at("id") << " " << raw[i].at("metric") << " pair " << raw[i].at("pair");
  }

  // The band statistic `last` (calibration.band_statistic): with the same window, a video's
  // score and minimum are its last 3-pair mean, recorded per band, and the class at the end is
  // read from them against the thresholds of the calibration videos' last means.
  calibrate_and_eval(eval_sets + functional_data +
                     " --set calibration.bands=" + (functional / "last.json").string() +
                     " --set eval.out=" + (functional / "last").string() +
                     " --set calibration.band_window=3 --set calibration.band_statistic=last");
  const auto last_bands = nlohmann::json::parse(read(functional / "last.json"));
  EXPECT_EQ(last_bands["models"]["failure"]["metrics"]["latent_pred_error"]["statistic"], "last");
  std::map<std::string, double> last_mean;  // by id, metric, model: the last pair's mean
  for (const auto& row : means)
    last_mean[row.at("id") + " " + row.at("metric") + " " + row.at("model")] =
        number(row.at("score"));
  std::size_t checked = 0;
  for (const auto& v : read_csv_rows(functional / "last/per_video.csv")) {
    // A combination's rows hold −ln p_c, and frame_scores.csv has none of its own.
    if (v.at("metric").find('(') != std::string::npos || v.at("quantile") != "0.9") continue;
    EXPECT_EQ(v.at("decision_at_end"), expected_decision(v)) << v.at("id") << " " << v.at("metric");
    for (const char* model : {"success", "failure"}) {
      const double expected = last_mean.at(v.at("id") + " " + v.at("metric") + " " + model);
      EXPECT_NEAR(number(v.at(std::string("score_") + model)), expected,
                  1e-9 * (1 + std::abs(expected)))
          << v.at("id") << " " << v.at("metric");
      EXPECT_EQ(v.at(std::string("min_") + model), v.at(std::string("score_") + model));
      ++checked;
    }
  }
  EXPECT_GT(checked, 0u);

  // calibration.latent_stats_tail and frame_stats_tail: each class's latent and frame statistics
  // are fitted on each of its statistics videos' last 3 latents and last 2 frames, not on all.
  r = run_wmfc("--quiet calibrate -c " + experiments + "/paper.yaml" + eval_sets + functional_data +
               " --set calibration.bands=" + (functional / "tail.json").string() +
               " --set calibration.frame_stats_tail=2 --set calibration.latent_stats_tail=3" +
               " --set calibration.knn_neighbours=2");  // a bank of 3 latents a video
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto tail_bands = nlohmann::json::parse(read(functional / "tail.json"));
  const std::string statistics_videos = read(data / "manifest_val_as_train.yaml");
  for (const char* model : {"success", "failure"}) {
    std::size_t videos = 0;  // the class's statistics (train) videos
    const std::string key = std::string("class: ") + model + ", split: train";
    for (std::size_t at = 0; (at = statistics_videos.find(key, at)) != std::string::npos;
         at += key.size())
      ++videos;
    ASSERT_GT(videos, 0u) << model;
    const auto& every_frame = windowed_bands["models"][model]["statistics"]["frame_stats"];
    const auto& tail = tail_bands["models"][model]["statistics"]["frame_stats"];
    EXPECT_EQ(tail["n_samples"].get<std::size_t>(), 2 * videos) << model;
    EXPECT_GT(every_frame["n_samples"].get<std::size_t>(), 2 * videos) << model;
    EXPECT_NE(tail["hash"], every_frame["hash"]) << model;
    const auto& every_latent = windowed_bands["models"][model]["statistics"]["latent"];
    const auto& latent_tail = tail_bands["models"][model]["statistics"]["latent"];
    EXPECT_EQ(latent_tail["n_samples"].get<std::size_t>(), 3 * videos) << model;
    EXPECT_GT(every_latent["n_samples"].get<std::size_t>(), 3 * videos) << model;
  }

  // The reader at the videos' own resolution (calibration.reader_resolution: source): calibrate
  // and eval read the 320x180 frames, not the models' 128x64, and the reader score of pair t is
  // the mean of 1 − confidence over frames t+2−8 … t+1 of what `wmfc read` reads on the video
  // (the oracle: the reader's own command, its confidences printed to 3 decimals). At 128x64
  // the micro dial is below the reader's 16 px: nothing reads there. With calibration.reader_rim
  // each confidence is weighed by the rim support the same command prints.
  const auto reader_run = [&](const std::string& resolution, bool rim) {
    const std::string name = "reader_" + resolution + (rim ? "_rim" : "");
    calibrate_and_eval(eval_sets + functional_data +
                       " --set calibration.bands=" + (functional / (name + ".json")).string() +
                       " --set eval.out=" + (functional / name).string() +
                       " --set calibration.metrics=[reader] --set eval.detector=reader" +
                       " --set calibration.reader_resolution=" + resolution +
                       " --set calibration.reader_rim=" + (rim ? "true" : "false"));
    std::map<std::string, std::vector<double>> scores;  // the success model's, by video id
    for (const auto& row : read_csv_rows(functional / name / "frame_scores.csv"))
      if (row.at("model") == "success") scores[row.at("id")].push_back(number(row.at("score")));
    return scores;
  };
  const auto at_source = reader_run("source", false);
  const auto at_source_rim = reader_run("source", true);
  const auto at_model = reader_run("model", false);
  ASSERT_EQ(at_source.size(), at_model.size());
  std::size_t read_at_source = 0;
  std::size_t rim_below_one = 0;  // frames read whose dial's rim did not show whole
  for (const auto& [id, pairs] : at_source) {
    for (double score : at_model.at(id))
      EXPECT_EQ(score, 1.0) << id;
    std::string path;  // the manifest's `path: videos/<file>,` of the video
    std::istringstream manifest(read(data / "manifest.yaml"));
    for (std::string line; std::getline(manifest, line);) {
      if (line.find("{id: " + id + ",") == std::string::npos) continue;
      const std::size_t from = line.find("path: ") + 6;
      path = line.substr(from, line.find(',', from) - from);
    }
    ASSERT_FALSE(path.empty()) << id;
    const auto readings = run_wmfc("--quiet read " + (data / path).string());
    ASSERT_EQ(readings.exit_code, 0) << readings.output;
    std::vector<double> unread;      // 1 − confidence of each frame, 1 when refused
    std::vector<double> unread_rim;  // 1 − confidence × rim support
    std::istringstream lines(readings.output);
    for (std::string line; std::getline(lines, line);) {
      if (line.empty() || line.front() != '{') continue;
      const auto j = nlohmann::json::parse(line);
      const bool readable = j["readable"].get<bool>();
      unread.push_back(readable ? 1.0 - j["confidence"].get<double>() : 1.0);
      unread_rim.push_back(
          readable ? 1.0 - j["confidence"].get<double>() * j["rim_support"].get<double>() : 1.0);
    }
    ASSERT_EQ(unread.size(), pairs.size() + 1) << id;
    const auto window_mean = [](const std::vector<double>& per_frame, std::size_t t) {
      const std::size_t first = t + 2 >= 8 ? t + 2 - 8 : 0;
      double sum = 0;
      for (std::size_t k = first; k <= t + 1; ++k)
        sum += per_frame[k];
      return sum / static_cast<double>(t + 2 - first);
    };
    const std::vector<double>& rim_pairs = at_source_rim.at(id);
    ASSERT_EQ(rim_pairs.size(), pairs.size()) << id;
    for (std::size_t t = 0; t < pairs.size(); ++t) {
      EXPECT_NEAR(pairs[t], window_mean(unread, t), 1e-3) << id << " pair " << t;
      EXPECT_NEAR(rim_pairs[t], window_mean(unread_rim, t), 2e-3) << id << " pair " << t;
      read_at_source += pairs[t] < 1.0 ? 1 : 0;
      rim_below_one += unread_rim[t + 1] > unread[t + 1] + 1e-3 ? 1 : 0;
    }
  }
  EXPECT_GT(read_at_source, 0u);  // the two resolutions read differently
  EXPECT_GT(rim_below_one, 0u);   // and the rim weighs some readings

  // The decoder's arithmetic is part of the scoring config: bands calibrated in one precision
  // (auto) are refused by an eval in the other.
  const std::string other_precision = wmfc::native_bfloat16_flag().empty() ? "bfloat16" : "float32";
  r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
               " --set calibration.tokenizer_precision=" + other_precision);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("bands were calibrated with a different config"), std::string::npos)
      << r.output;

  // Bands calibrated with another failure model are refused.
  r = run_wmfc(
      "--quiet train -c " + experiments + "/failure.yaml" + sets +
      " --set seed=7 --set train.epochs=1 --set train.out=" + (dir.path / "failure2").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
               " --set calibration.failure_run=" + (dir.path / "failure2").string());
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("bands were calibrated with a different failure model"),
            std::string::npos)
      << r.output;
}

// The same micro pipeline in the latent space of the cosmos backend: the reduced-width
// Cosmos tokenizer with seeded random weights (tests/models/data, from the reference), no
// tokenizer training: encode → train both models (the composite loss through its decoder, the
// perceptual term on its encoder features) → calibrate → eval.
TEST(Pipeline, MicroScaleWithTheCosmosBackend) {
  TempDir dir;
  const std::string experiments = std::string(WMFC_SOURCE_DIR) + "/experiments";
  const fs::path data = dir.path / "data";
  auto r = synth_micro(experiments, data);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string sets =
      " --set data.manifest=" + (data / "manifest.yaml").string() +
      " --set cache.dir=" + (dir.path / "cache").string() +
      " --set tokenizer.backend=cosmos --set tokenizer.cosmos.weights=" + WMFC_SOURCE_DIR +
      "/tests/models/data/cosmos_reduced_weights.safetensors" +
      " --set data.trim_frames=0 --set data.resolution=[128,64]";
  r = run_wmfc("--quiet encode -c " + experiments + "/common.yaml" + sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 hits"), std::string::npos) << r.output;
  for (const char* model : {"success", "failure"}) {
    r = run_wmfc("--quiet train -c " + experiments + "/" + model + ".yaml" + sets +
                 " --set train.epochs=1 --set train.out=" + (dir.path / model).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(count_lines(dir.path / model / "metrics.csv"), 2) << model;
    EXPECT_NE(read(dir.path / model / "config.resolved.yaml").find("backend: cosmos"),
              std::string::npos);
  }
  const std::string eval_sets =
      sets + " --set calibration.success_run=" + (dir.path / "success").string() +
      " --set calibration.failure_run=" + (dir.path / "failure").string() +
      " --set calibration.bands=" + (dir.path / "bands.json").string() +
      " --set eval.out=" + (dir.path / "eval").string();
  r = run_wmfc("--quiet calibrate -c " + experiments + "/paper.yaml" + eval_sets);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("| Latent pred. error | success | 1 |"), std::string::npos) << r.output;
  r = run_wmfc("--quiet eval -c " + experiments + "/paper.yaml" + eval_sets +
               " --quantile 0.9 0.95 1.0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto videos = read_csv_rows(dir.path / "eval/per_video.csv");
  ASSERT_EQ(videos.size(), 3u * 11u * 3u);
  for (const auto& v : videos) {
    EXPECT_EQ(v.at("decision_at_end"), expected_decision(v)) << v.at("id") << " " << v.at("metric");
  }
}

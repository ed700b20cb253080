#include "pipeline/evaluate.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <iterator>
#include <optional>

#include "calibration/scores.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/progress.h"
#include "eval/combination.h"
#include "pipeline/score_cache.h"
#include "pipeline/shard.h"

namespace wmfc {
namespace {

void add_seconds(std::atomic<double>& total, std::chrono::steady_clock::duration d) {
  const double seconds = std::chrono::duration<double>(d).count();
  double now = total.load();
  while (!total.compare_exchange_weak(now, now + seconds)) {
  }
}

}  // namespace

EvaluationRows evaluate(const Experiment& e, const Bands& bands, const DetectorModels& models,
                        const std::vector<std::string>& metrics, const Manifest& manifest,
                        LatentCache& cache, int workers) {
  const EvalOptions& options = e.eval.options;
  const std::vector<const ManifestEntry*> test = manifest.select(Split::kTest);
  if (test.empty()) {
    throw DataError(manifest.file.string() + ": the test split is empty\n" +
                    manifest.counts_table());
  }
  main_process_first([&] { cache.ensure(test); });  // data parallel: rank 0 fills the cache

  std::vector<std::pair<std::string, std::vector<DecisionFunction>>> functions;
  for (const auto& metric : metrics) {
    std::vector<DecisionFunction> per_quantile;
    for (double q : options.quantiles) {
      per_quantile.emplace_back(PerClass<MetricBand>{bands.band(VideoClass::kSuccess, metric),
                                                     bands.band(VideoClass::kFailure, metric)},
                                q);
      per_quantile.back().set_undecided_as(options.tables.undecided_as);
    }
    functions.emplace_back(metric, std::move(per_quantile));
  }
  const auto functions_of = [&](const std::string& metric) -> const std::vector<DecisionFunction>& {
    for (const auto& [m, per_quantile] : functions) {
      if (m == metric) return per_quantile;
    }
    // stage::eval refuses such a combination before any scoring, naming the option.
    throw RuntimeError("evaluate: the combined metric '" + metric + "' is not evaluated");
  };
  std::vector<CombinedDecisionFunction> combined;  // each combination at each quantile
  for (const Combination& combination : options.combinations) {
    // A detector that cannot fire at q cannot at a higher level either (its α only shrinks):
    // the notes of the lowest such level say it once.
    std::optional<double> silent_from;
    std::vector<std::string> notes;
    for (std::size_t q = 0; q < options.quantiles.size(); ++q) {
      std::vector<DecisionFunction> parts;
      for (const std::string& metric : combination.metrics)
        parts.push_back(functions_of(metric)[q]);
      combined.emplace_back(combination, std::move(parts));
      std::vector<std::string> here = combined.back().silent_detector_notes();
      if (!here.empty() && (!silent_from || options.quantiles[q] < *silent_from)) {
        silent_from = options.quantiles[q];
        notes = std::move(here);
      }
    }
    const bool higher =
        silent_from && std::any_of(options.quantiles.begin(), options.quantiles.end(),
                                   [&](double q) { return q > *silent_from; });
    // A warning for the verdict's detector; the other combinations are rows of the tables only.
    const auto level =
        combination.key() == options.detector ? spdlog::level::warn : spdlog::level::info;
    for (const std::string& note : notes)
      spdlog::log(level, "{}{}", note, higher ? "; so at every higher level evaluated" : "");
  }

  const bool frames = models.success->needs_frames();
  const bool features = models.success->needs_frame_features();
  // Both models' scorers share the readings (calibration.reader_resolution is one option).
  const std::optional<ReaderResolution> readings =
      models.success->needs_readings()
          ? std::optional<ReaderResolution>(models.success->reader_resolution())
          : std::nullopt;
  std::optional<ScoreCache> score_cache;
  std::vector<LatentKey> keys;  // of every test video, for the score cache
  if (options.score_cache) {
    score_cache.emplace(
        *options.score_cache,
        scoring_identity(bands, metrics, e.calibration.options.tokenizer_precision));
    for (const ManifestEntry* entry : test)
      keys.push_back(cache.key_for(*entry));  // before the workers: key_for is not thread-safe
  }
  std::atomic<double> read_seconds{0.0};
  std::atomic<double> score_seconds{0.0};
  Progress progress("eval", static_cast<std::int64_t>(test.size()), "videos");
  // Both models' scores of every video, packed (a data-parallel job scores a share of the videos
  // per rank and rank 0 gets them all).
  const std::vector<std::string> packed = for_each_video_sharded(
      test, workers, progress, [&](std::size_t i, const ManifestEntry& entry) {
        if (score_cache) {
          if (std::optional<std::string> kept = score_cache->read(entry, keys[i])) return *kept;
        }
        const auto t0 = std::chrono::steady_clock::now();
        // The reader reads each frame once for both models (the reader score is the same).
        const ScoringVideo v = load_scoring_video(entry, cache, e.data, frames, features, readings,
                                                  models.success->reader_rim());
        const auto t1 = std::chrono::steady_clock::now();
        std::string scores = pack_scores(
            {models.success->score_video(v.latents, v.frames, v.features, -1, v.readings),
             models.failure->score_video(v.latents, v.frames, v.features, -1, v.readings)});
        add_seconds(read_seconds, t1 - t0);
        add_seconds(score_seconds, std::chrono::steady_clock::now() - t1);
        if (score_cache) score_cache->write(entry, keys[i], scores);
        return scores;
      });
  progress.finish();
  spdlog::info(
      "eval: reading videos, latents and gauge readings {:.1f} s, scoring {:.1f} s (summed over "
      "workers)",
      read_seconds.load(), score_seconds.load());
  if (score_cache) {
    spdlog::info("eval: {} of {} videos' scores from the score cache {}", score_cache->hits(),
                 videos_of_rank(test.size()).size(), score_cache->folder().string());
  }
  if (!is_main_process()) return {};

  // Each video's rows are collected apart and joined in manifest order, so the files do
  // not depend on which worker finished first.
  std::vector<EvaluationRows> per_video(test.size());
  for (std::size_t i = 0; i < test.size(); ++i) {
    const ManifestEntry& entry = *test[i];
    const std::vector<PairScores> scores = unpack_scores(packed[i]);
    const PairScores& s = scores.at(0);
    const PairScores& f = scores.at(1);
    const PairTiming timing{entry.fps, e.data.skip};
    EvaluationRows& out = per_video[i];
    for (const auto& [metric, per_quantile] : functions) {
      // The scores each band's thresholds apply to (standardised, for a functional band).
      append_frame_scores(out.frames, entry, metric, VideoClass::kSuccess,
                          bands.band(VideoClass::kSuccess, metric).banded(s.at(metric)), timing);
      append_frame_scores(out.frames, entry, metric, VideoClass::kFailure,
                          bands.band(VideoClass::kFailure, metric).banded(f.at(metric)), timing);
      for (const DecisionFunction& function : per_quantile) {
        out.decisions.push_back(
            per_video_row(entry, function.decide({s.at(metric), f.at(metric)}, timing)));
      }
    }
    for (const CombinedDecisionFunction& function : combined) {
      std::vector<PerClass<std::vector<double>>> parts;
      for (const std::string& metric : function.combination().metrics) {
        parts.push_back({s.at(metric), f.at(metric)});
      }
      out.decisions.push_back(per_video_row(entry, function.decide(parts, timing)));
    }
  }
  EvaluationRows rows;
  for (EvaluationRows& video : per_video) {
    rows.decisions.insert(rows.decisions.end(), video.decisions.begin(), video.decisions.end());
    rows.frames.insert(rows.frames.end(), std::make_move_iterator(video.frames.begin()),
                       std::make_move_iterator(video.frames.end()));
  }
  return rows;
}

}  // namespace wmfc

#include "pipeline/calibrate.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>

#include "calibration/frame_stats.h"
#include "calibration/scores.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/progress.h"
#include "core/video.h"
#include "pipeline/shard.h"

namespace wmfc {
namespace {

std::vector<const ManifestEntry*> required(const Manifest& manifest, Split split, VideoClass c,
                                           const std::string& purpose) {
  auto entries = manifest.select(split, c);
  if (entries.empty()) {
    throw DataError(manifest.file.string() + ": no " + to_string(split) + " videos of class " +
                    to_string(c) + " to " + purpose + "\n" + manifest.counts_table());
  }
  return entries;
}

// μ, PCA basis and Ledoit–Wolf covariance of every latent z of the statistics videos, or of each
// video's last calibration.latent_stats_tail latents (with knn_distance, their projections too:
// the bank, video by video in `videos`' order), and the same for their frame statistics (full
// space: 7 dims) of every frame, or of each video's last calibration.frame_stats_tail frames;
// all of a shorter video's.
void fit_statistics(const Experiment& e, const std::vector<const ManifestEntry*>& videos,
                    LatentCache& cache, PairScorer& scorer, ModelBands& bands, VideoClass model,
                    int workers) {
  const bool latent = scorer.needs_latent_statistics();
  const bool frames = scorer.needs_frame_features();
  if (!latent && !frames) return;
  std::vector<torch::Tensor> latents(videos.size());
  std::vector<std::int64_t> rows(videos.size());
  std::vector<torch::Tensor> features(videos.size());
  Progress progress(fmt::format("{} statistics", to_string(model)),
                    static_cast<std::int64_t>(videos.size()), "videos");
  for_each_video(videos, workers, progress, [&](std::size_t i, const ManifestEntry& entry) {
    if (latent) {
      latents[i] =
          last_rows(cache.latents(entry).flatten(1), e.calibration.options.latent_stats_tail);
      rows[i] = latents[i].size(0);
    }
    if (frames) {
      features[i] =
          last_rows(frame_stats_features(read_video(entry.path, e.data.read_options()).frames),
                    e.calibration.options.frame_stats_tail);
    }
  });
  progress.finish();
  if (latent) {
    LatentStatsOptions options = e.calibration.options.statistics;
    if (scorer.needs_neighbours()) options.neighbours = e.calibration.options.knn_neighbours;
    const LatentStatistics stats = LatentStatistics::fit(torch::cat(latents), options, rows);
    const std::int64_t tail = e.calibration.options.latent_stats_tail;
    spdlog::info(
        "{} latent statistics: {} samples of {} dims ({}), PCA {} dims keeping {:.1f}% of the "
        "variance, Ledoit-Wolf shrinkage rho = {:.4f}{}",
        to_string(model), stats.n_samples(), stats.dim(),
        tail > 0 ? fmt::format("each video's last {}", tail) : "every latent",
        stats.subspace_dims(), 100.0 * stats.explained_variance(), stats.shrinkage(),
        stats.neighbours() > 0 ? fmt::format(", kNN bank of {} videos (k = {})",
                                             stats.bank_videos(), stats.neighbours())
                               : std::string());
    scorer.set_latent_statistics(stats);
    bands.statistics["latent"] = stats;
  }
  if (frames) {
    LatentStatsOptions full;
    full.pca_dims = 0;
    const LatentStatistics stats = LatentStatistics::fit(torch::cat(features), full);
    const std::int64_t tail = e.calibration.options.frame_stats_tail;
    spdlog::info("{} frame statistics: {} frames ({}), Ledoit-Wolf shrinkage rho = {:.4f}",
                 to_string(model), stats.n_samples(),
                 tail > 0 ? fmt::format("each video's last {}", tail) : "every frame",
                 stats.shrinkage());
    scorer.set_frame_statistics(stats);
    bands.statistics["frame_stats"] = stats;
  }
}

// Every pair score of each video, in `videos`' order, on rank 0 (other ranks of a data-parallel
// job score their share and get an empty list). `bank`: the statistics videos, whose own rows
// the kNN distance of a video among them leaves out.
std::vector<PairScores> score_videos(const Experiment& e,
                                     const std::vector<const ManifestEntry*>& videos,
                                     LatentCache& cache, const PairScorer& scorer, int workers,
                                     const std::string& what,
                                     const std::vector<const ManifestEntry*>& bank) {
  const auto bank_video = [&](const ManifestEntry& entry) -> std::int64_t {
    const auto it = std::find(bank.begin(), bank.end(), &entry);
    return it == bank.end() ? -1 : static_cast<std::int64_t>(it - bank.begin());
  };
  Progress progress(what, static_cast<std::int64_t>(videos.size()), "videos");
  const std::vector<std::string> packed = for_each_video_sharded(
      videos, workers, progress, [&](std::size_t /*i*/, const ManifestEntry& entry) {
        const ScoringVideo v = load_scoring_video(
            entry, cache, e.data, scorer.needs_frames(), scorer.needs_frame_features(),
            scorer.needs_readings() ? std::optional<ReaderResolution>(scorer.reader_resolution())
                                    : std::nullopt,
            scorer.reader_rim());
        return pack_scores(
            {scorer.score_video(v.latents, v.frames, v.features, bank_video(entry), v.readings)});
      });
  progress.finish();
  std::vector<PairScores> scores;
  if (!is_main_process()) return scores;
  for (const std::string& video : packed)
    scores.push_back(unpack_scores(video).at(0));
  return scores;
}

}  // namespace

Bands calibrate(const Experiment& e, DetectorModels& models, const Manifest& manifest,
                LatentCache& cache, int workers) {
  const CalibrationOptions& c = e.calibration.options;
  Bands bands;
  bands.quantiles = c.quantiles;
  bands.provenance = models.provenance;
  bands.experiment = e.config.resolved_yaml_relative_to(
      std::filesystem::absolute(e.calibration.bands).lexically_normal().parent_path());
  bands.experiment_paths_relative = true;
  for (VideoClass model : {VideoClass::kSuccess, VideoClass::kFailure}) {
    const auto stats_videos = required(manifest, c.stats_split, model, "fit statistics on");
    const auto calib_videos = required(manifest, Split::kCalib, model, "calibrate on");
    std::vector<const ManifestEntry*> all = stats_videos;
    all.insert(all.end(), calib_videos.begin(), calib_videos.end());
    main_process_first([&] { cache.ensure(all); });  // data parallel: rank 0 fills the cache

    PairScorer& scorer = models.scorer(model);
    ModelBands& mb = model == VideoClass::kSuccess ? bands.success : bands.failure;
    mb.stats_split = to_string(c.stats_split);
    mb.calibration =
        fmt::format("calib split, class {}, {} videos", to_string(model), calib_videos.size());
    if (c.band == BandShape::kFunctional) {  // before any scoring
      check_profile_videos(stats_videos.size(), fmt::format("{} band ({} split)", to_string(model),
                                                            to_string(c.stats_split)));
    }
    fit_statistics(e, stats_videos, cache, scorer, mb, model, workers);

    // Per video, per metric, the pair scores, kept in manifest order (a data-parallel job scores
    // a share of the videos per rank; rank 0 makes the bands).
    const std::vector<PairScores> calib_scores =
        score_videos(e, calib_videos, cache, scorer, workers,
                     fmt::format("{} calibration", to_string(model)), stats_videos);
    std::map<std::string, BandProfile> profiles;  // functional bands: μ_t, σ_t per metric
    if (c.band == BandShape::kFunctional) {
      const std::vector<PairScores> stats_scores =
          score_videos(e, stats_videos, cache, scorer, workers,
                       fmt::format("{} band profile", to_string(model)), stats_videos);
      if (!is_main_process()) continue;
      std::map<std::string, std::vector<std::vector<double>>> trajectories;
      for (const PairScores& video : stats_scores) {
        for (const auto& [metric, pairs] : video)
          trajectories[metric].push_back(pairs);
      }
      for (const auto& [metric, per_video] : trajectories) {
        profiles[metric] =
            fit_band_profile(per_video, fmt::format("{} band of {} ({} split)", to_string(model),
                                                    metric, to_string(c.stats_split)));
      }
    }
    if (!is_main_process()) continue;
    std::map<std::string, std::vector<std::pair<std::string, double>>> maxima, minima;
    // Under calibration.band_reference: pair, each video's banded trajectory, by metric and id.
    std::map<std::string, std::map<std::string, std::vector<double>>> banded_trajectories;
    for (std::size_t i = 0; i < calib_videos.size(); ++i) {
      for (const auto& [metric, pairs] : calib_scores[i]) {
        MetricBand shape;  // the band's transform of its scores: profile, window, statistic
        if (auto it = profiles.find(metric); it != profiles.end()) shape.profile = it->second;
        shape.window = c.band_window;
        shape.statistic = c.band_statistic;
        std::vector<double> banded = shape.banded(pairs);
        const auto [max, min] = shape.trajectory(banded);
        maxima[metric].emplace_back(calib_videos[i]->id, max);
        minima[metric].emplace_back(calib_videos[i]->id, min);
        if (c.band_reference == BandReference::kPair)
          banded_trajectories[metric][calib_videos[i]->id] = std::move(banded);
      }
    }
    for (auto& [metric, video_maxima] : maxima) {
      MetricBand& band = mb.metrics[metric];
      band = c.test == ScoreTest::kTwoSided
                 ? make_two_sided_band(metric, std::move(video_maxima), std::move(minima[metric]),
                                       c.quantile_method)
                 : make_band(metric, std::move(video_maxima), c.quantile_method);
      if (auto it = profiles.find(metric); it != profiles.end()) band.profile = it->second;
      band.window = c.band_window;
      band.statistic = c.band_statistic;
      band.reference = c.band_reference;
      if (band.reference == BandReference::kPair) {
        for (const std::string& video : band.videos)
          band.trajectories.push_back(std::move(banded_trajectories[metric][video]));
        band.index_pairs();
      }
    }
  }
  return bands;
}

}  // namespace wmfc

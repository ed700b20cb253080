// Scoring loops shared out between the ranks of a data-parallel job (core/distributed.h): video i
// goes to rank i mod N, and rank 0 collects every video's result, so that `calibrate`, `eval` and
// `encode` run as N processes and rank 0 writes what one process would (docs/distributed.md).
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "calibration/scorer.h"
#include "core/manifest.h"
#include "core/progress.h"

namespace wmfc {

// The indices of the `count` videos this rank handles, in order: rank, rank + N, … of a job of
// N ranks; in a single process all of them.
std::vector<std::size_t> videos_of_rank(std::size_t count);

// Runs task(index, video) for this rank's videos (videos_of_rank), `workers` at once
// (for_each_video), and returns on rank 0 — or in a single process — what the task returned for
// every video, by index; on the other ranks an empty vector. The first error of a task is rethrown
// on its rank; the others then fail in the gathering, naming that a rank ended.
std::vector<std::string> for_each_video_sharded(
    const std::vector<const ManifestEntry*>& videos, int workers, Progress& progress,
    const std::function<std::string(std::size_t index, const ManifestEntry& video)>& task);

// PairScores as bytes and back, the doubles bit for bit (a NaN or ∞ score included).
std::string pack_scores(const std::vector<PairScores>& scores);
// DataError for bytes that pack_scores did not write.
std::vector<PairScores> unpack_scores(const std::string& bytes);

}  // namespace wmfc

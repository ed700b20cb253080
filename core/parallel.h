// Work spread over several threads, for jobs made of independent pieces (the videos that
// `wmfc calibrate` and `wmfc eval` score).
#pragma once

#include <cstdint>
#include <functional>

namespace wmfc {

class Progress;

// Runs task(i) for every i in [0, n) on `workers` threads, each taking the next index as it
// becomes free; the calling thread is one of them. While they run, LibTorch's intra-op thread
// count and OpenBLAS's are `threads_per_worker` (both process-wide; the caller's counts are
// restored at the end).
// `progress` (optional) advances by one after each task, under a lock. The first exception a
// task throws keeps the remaining indices from starting and is rethrown once every worker has
// stopped. workers <= 1 runs the tasks in order on the calling thread.
void parallel_for_each(std::int64_t n, int workers, int threads_per_worker,
                       const std::function<void(std::int64_t index)>& task,
                       Progress* progress = nullptr);

}  // namespace wmfc

// Prefetching batch loader: worker threads collate the batches of one epoch ahead of the
// training thread, in order, with at most `workers + 1` batches in flight.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "training/task.h"

namespace wmfc {

class BatchLoader {
 public:
  // Batches are consecutive chunks of `order` of `batch_size` (the last may be smaller).
  BatchLoader(const TrainingTask& task, Phase phase, std::vector<std::int64_t> order,
              std::int64_t batch_size, int workers, std::int64_t first_batch = 0);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  std::int64_t batches() const { return batches_; }
  // The next batch in order; rethrows a worker's exception. Precondition: more batches remain.
  Batch next();

 private:
  void work();
  const TrainingTask& task_;
  Phase phase_;
  std::vector<std::int64_t> order_;
  std::int64_t batch_size_;
  std::int64_t batches_;
  std::int64_t next_to_claim_;
  std::int64_t next_to_return_;
  std::int64_t window_;
  std::map<std::int64_t, Batch> ready_;
  std::exception_ptr error_;
  bool stopping_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::thread> threads_;
};

}  // namespace wmfc

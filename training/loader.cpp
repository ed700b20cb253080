#include "training/loader.h"

#include <algorithm>

namespace wmfc {

BatchLoader::BatchLoader(const TrainingTask& task, Phase phase, std::vector<std::int64_t> order,
                         std::int64_t batch_size, int workers, std::int64_t first_batch)
    : task_(task),
      phase_(phase),
      order_(std::move(order)),
      batch_size_(batch_size),
      batches_((static_cast<std::int64_t>(order_.size()) + batch_size - 1) / batch_size),
      next_to_claim_(first_batch),
      next_to_return_(first_batch),
      window_(std::max(1, workers) + 1) {
  for (int i = 0; i < std::max(1, workers); ++i)
    threads_.emplace_back([this] { work(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_)
    t.join();
}

void BatchLoader::work() {
  for (;;) {
    std::int64_t index;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] {
        return stopping_ || next_to_claim_ >= batches_ ||
               next_to_claim_ < next_to_return_ + window_;
      });
      if (stopping_ || next_to_claim_ >= batches_) return;
      index = next_to_claim_++;
    }
    try {
      const auto begin = order_.begin() + index * batch_size_;
      const auto end =
          order_.begin() + std::min<std::int64_t>((index + 1) * batch_size_,
                                                  static_cast<std::int64_t>(order_.size()));
      Batch batch = task_.load(phase_, std::vector<std::int64_t>(begin, end));
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(index, std::move(batch));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
    cv_.notify_all();
  }
}

Batch BatchLoader::next() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return error_ || ready_.count(next_to_return_); });
  if (error_) std::rethrow_exception(error_);
  Batch batch = std::move(ready_.at(next_to_return_));
  ready_.erase(next_to_return_);
  ++next_to_return_;
  lock.unlock();
  cv_.notify_all();
  return batch;
}

}  // namespace wmfc

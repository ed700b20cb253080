#include "core/parallel.h"

#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "core/progress.h"
#include "core/runtime.h"

namespace wmfc {

void parallel_for_each(std::int64_t n, int workers, int threads_per_worker,
                       const std::function<void(std::int64_t index)>& task, Progress* progress) {
  if (n <= 0) return;
  if (workers <= 1 || n == 1) {
    for (std::int64_t i = 0; i < n; ++i) {
      task(i);
      if (progress) progress->advance();
    }
    return;
  }
  const int count = static_cast<int>(std::min<std::int64_t>(workers, n));
  const int caller_threads = torch::get_num_threads();
  // OpenBLAS's pool is shared by all workers: at the caller's size, the workers' calls compete
  // for it (calibrate at 2 workers: 12 % slower, docs/runtime.md).
  const int caller_blas_threads = blas_threads();
  set_blas_threads(threads_per_worker);
  std::atomic<std::int64_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mutex;
  std::exception_ptr error;

  const auto work = [&] {
    torch::set_num_threads(std::max(1, threads_per_worker));
    while (!failed) {
      const std::int64_t i = next++;
      if (i >= n) break;
      try {
        task(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        failed = true;
        break;
      }
      if (progress) {
        const std::lock_guard<std::mutex> lock(mutex);
        progress->advance();
      }
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(count - 1));
  for (int w = 1; w < count; ++w)
    threads.emplace_back(work);
  work();
  for (auto& thread : threads)
    thread.join();
  torch::set_num_threads(caller_threads);
  if (caller_blas_threads > 0) set_blas_threads(caller_blas_threads);
  if (error) std::rethrow_exception(error);
}

}  // namespace wmfc

#include "core/parallel.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/runtime.h"

namespace {

TEST(ParallelForEach, RunsEveryIndexOnceOnSeveralThreads) {
  std::vector<std::atomic<int>> visits(200);
  std::mutex mutex;
  std::set<std::thread::id> threads;
  wmfc::parallel_for_each(200, 3, 1, [&](std::int64_t i) {
    ++visits[static_cast<std::size_t>(i)];
    const std::lock_guard<std::mutex> lock(mutex);
    threads.insert(std::this_thread::get_id());
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  });
  for (const auto& v : visits)
    EXPECT_EQ(v.load(), 1);
  EXPECT_GE(threads.size(), 2u);
  EXPECT_LE(threads.size(), 3u);
  EXPECT_EQ(threads.count(std::this_thread::get_id()), 1u);  // the caller works too
}

TEST(ParallelForEach, OneWorkerRunsInOrderOnTheCallingThread) {
  std::vector<std::int64_t> order;
  const std::thread::id caller = std::this_thread::get_id();
  wmfc::parallel_for_each(5, 1, 1, [&](std::int64_t i) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(i);
  });
  EXPECT_EQ(order, (std::vector<std::int64_t>{0, 1, 2, 3, 4}));
  wmfc::parallel_for_each(0, 4, 1, [&](std::int64_t) { FAIL() << "no index to run"; });
}

TEST(ParallelForEach, EachWorkerGetsItsThreadCountAndTheCallerKeepsItsOwn) {
  wmfc::set_threads(2);
  const int blas = wmfc::blas_threads();  // 2, or what OPENBLAS_NUM_THREADS says
  ASSERT_GT(blas, 0) << "LibTorch's BLAS is not OpenBLAS";
  std::atomic<int> wrong{0};
  std::atomic<int> wrong_blas{0};
  wmfc::parallel_for_each(8, 2, 1, [&](std::int64_t) {
    if (torch::get_num_threads() != 1) ++wrong;
    if (!std::getenv("OPENBLAS_NUM_THREADS") && wmfc::blas_threads() != 1) ++wrong_blas;
  });
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(wrong_blas.load(), 0);
  EXPECT_EQ(torch::get_num_threads(), 2);
  EXPECT_EQ(wmfc::blas_threads(), blas);
}

TEST(ParallelForEach, RethrowsTheFirstErrorAfterAllWorkersStop) {
  std::atomic<int> started{0};
  try {
    wmfc::parallel_for_each(1000, 2, 1, [&](std::int64_t i) {
      ++started;
      if (i == 3) throw std::runtime_error("video 3 is corrupt");
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    });
    FAIL() << "expected the task's error";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "video 3 is corrupt");
  }
  EXPECT_LT(started.load(), 1000);  // the rest were not started
}

}  // namespace

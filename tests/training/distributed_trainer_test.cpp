// Data-parallel training (Trainer::distribute) against one process with the whole batch: the ranks
// run as threads of this test, each with its own Gloo process group on a loopback port.
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <functional>
#include <thread>

#include "core/distributed.h"
#include "core/launcher.h"
#include "tests/core/loopback.h"
#include "tests/core/test_util.h"
#include "tests/training/regression_task.h"

namespace fs = std::filesystem;
using wmfc::test::add_callbacks;
using wmfc::test::flat_weights;
using wmfc::test::options;
using wmfc::test::rank_options;
using wmfc::test::RegressionTask;
using wmfc::test::StopAfter;
using wmfc::test::TempDir;

namespace {

// The logger exists before a test starts threads that log, as main sets logging up before any
// work (libspdlog's own lazy set-up is invisible to ThreadSanitizer).
const auto kLogger = spdlog::default_logger();

// Runs `body(rank, group)` on `world` threads, one group each; rethrows the first failure.
void run_ranks(int world,
               const std::function<void(int, std::shared_ptr<wmfc::DistributedGroup>)>& body) {
  const int port = wmfc::free_local_port();
  std::vector<std::thread> threads;
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(world));
  for (int rank = 0; rank < world; ++rank) {
    threads.emplace_back([&, rank] {
      try {
        body(rank, std::make_shared<wmfc::DistributedGroup>(rank_options(rank, world, port)));
      } catch (...) {
        errors[static_cast<std::size_t>(rank)] = std::current_exception();
      }
    });
  }
  for (auto& t : threads)
    t.join();
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

// 97 training samples: a last global batch of 1, which leaves rank 1 without samples there.
constexpr std::int64_t kTrain = 97;
constexpr std::int64_t kVal = 33;

}  // namespace

// What "the same" means: the summation order of the gradients differs (two half-batch sums added
// instead of one sum), so the weights agree to float32 rounding, not bit for bit.
TEST(DistributedTrainer, TwoRanksOfBatch16MatchOneRankOfBatch32) {
  TempDir one_dir, two_dir;
  RegressionTask single(kTrain, kVal);
  wmfc::Trainer one(options(3).batch_size(32));
  auto one_run = add_callbacks(one, one_dir.path);
  one.fit(single);

  std::vector<RegressionTask> tasks;
  tasks.reserve(2);
  tasks.emplace_back(kTrain, kVal);
  tasks.emplace_back(kTrain, kVal);
  std::vector<nlohmann::json> rows(2);
  run_ranks(2, [&](int rank, std::shared_ptr<wmfc::DistributedGroup> group) {
    wmfc::Trainer trainer(options(3).batch_size(16));
    trainer.distribute(group);
    auto run = add_callbacks(trainer, two_dir.path);
    EXPECT_EQ(trainer.is_main(), rank == 0);
    trainer.fit(tasks[static_cast<std::size_t>(rank)]);
    EXPECT_EQ(trainer.global_step(), 3 * 4);  // ⌈97 / 32⌉ steps per epoch
    auto metrics = run.logger->rows();
    for (auto& row : metrics) {
      row.erase("epoch_time_s");  // wall clock: each rank's own
      row.erase("pairs_per_s");
    }
    rows[static_cast<std::size_t>(rank)] = metrics;
  });

  const auto reference = flat_weights(single.module());
  for (auto& task : tasks) {
    EXPECT_TRUE(torch::allclose(flat_weights(task.module()), reference, 1e-5, 1e-6))
        << flat_weights(task.module()) << " vs " << reference;
  }
  // Every rank holds the same weights and the same metrics (early stopping agrees).
  EXPECT_TRUE(torch::equal(flat_weights(tasks[0].module()), flat_weights(tasks[1].module())));
  EXPECT_EQ(rows[0], rows[1]);
  ASSERT_EQ(rows[0].size(), 3u);
  for (std::size_t e = 0; e < 3; ++e) {
    for (const char* key : {"train_loss", "val_loss", "val_mae", "grad_norm"}) {
      EXPECT_NEAR(rows[0][e][key].get<double>(), one_run.logger->rows()[e][key].get<double>(),
                  1e-5 * std::abs(one_run.logger->rows()[e][key].get<double>()))
          << key << " epoch " << e + 1;
    }
  }
  // Only rank 0 wrote files: they are there, once.
  EXPECT_TRUE(fs::exists(two_dir.path / "last.pt"));
  EXPECT_TRUE(fs::exists(two_dir.path / "metrics.csv"));
}

// Interrupted mid-epoch as two ranks, resumed as one with the whole batch: the run ends where an
// uninterrupted single-process run ends (the checkpoint records the samples, not the steps).
TEST(DistributedTrainer, ResumesAtAnotherWorldSize) {
  TempDir straight_dir, split_dir;
  RegressionTask straight(kTrain, kVal);
  wmfc::Trainer full(options(3).batch_size(32));
  add_callbacks(full, straight_dir.path);
  full.fit(straight);

  std::vector<RegressionTask> tasks;
  tasks.reserve(2);
  tasks.emplace_back(kTrain, kVal);
  tasks.emplace_back(kTrain, kVal);
  wmfc::clear_stop_signal();
  std::vector<std::string> messages(2);
  run_ranks(2, [&](int rank, std::shared_ptr<wmfc::DistributedGroup> group) {
    wmfc::Trainer trainer(options(3).batch_size(16));
    trainer.distribute(group);
    add_callbacks(trainer, split_dir.path);
    // Rank 1 alone sees the signal (the flag is per process, so it is raised before the step
    // whose reduction carries it): both ranks stop after the same step.
    if (rank == 1) trainer.add_callback(std::make_shared<StopAfter>(6));  // epoch 2, step 2
    messages[static_cast<std::size_t>(rank)] =
        wmfc::test::error_of([&] { trainer.fit(tasks[static_cast<std::size_t>(rank)]); });
  });
  wmfc::clear_stop_signal();
  EXPECT_EQ(messages[0], messages[1]);
  EXPECT_NE(messages[0].find("interrupted at epoch 2"), std::string::npos) << messages[0];

  RegressionTask resumed(kTrain, kVal);
  wmfc::Trainer rest(options(3).batch_size(32));
  add_callbacks(rest, split_dir.path);
  rest.fit(resumed, split_dir.path / "last.pt");
  EXPECT_TRUE(
      torch::allclose(flat_weights(resumed.module()), flat_weights(straight.module()), 1e-5, 1e-6));
}

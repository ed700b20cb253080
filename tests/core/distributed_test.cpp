#include "core/distributed.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>

#include <functional>
#include <thread>

#include "core/errors.h"
#include "core/launcher.h"
#include "tests/core/loopback.h"
#include "tests/core/test_util.h"

using wmfc::test::error_of;
using wmfc::test::rank_options;

namespace {

// The logger exists before a test starts threads that log, as main sets logging up before any
// work (libspdlog's own lazy set-up is invisible to ThreadSanitizer).
const auto kLogger = spdlog::default_logger();

// Sets environment variables for the test's lifetime.
class Environment {
 public:
  using Values = std::vector<std::pair<std::string, std::string>>;
  explicit Environment(const Values& values) {
    for (const auto& [name, value] : values) {
      names_.push_back(name);
      ::setenv(name.c_str(), value.c_str(), 1);
    }
  }
  ~Environment() {
    for (const auto& name : names_)
      ::unsetenv(name.c_str());
  }

 private:
  std::vector<std::string> names_;
};

}  // namespace

TEST(Distributed, OptionsFollowTorchrunsVariables) {
  {
    Environment env(Environment::Values{{"WORLD_SIZE", "4"},
                                        {"RANK", "3"},
                                        {"LOCAL_RANK", "1"},
                                        {"MASTER_ADDR", "10.0.0.7"},
                                        {"MASTER_PORT", "29511"},
                                        {"WMFC_DIST_TIMEOUT", "12"}});
    const auto o = wmfc::distributed_options_from_environment();
    EXPECT_EQ(o.world_size, 4);
    EXPECT_EQ(o.rank, 3);
    EXPECT_EQ(o.local_rank, 1);
    EXPECT_EQ(o.master_addr, "10.0.0.7");
    EXPECT_EQ(o.master_port, 29511);
    EXPECT_EQ(o.timeout, std::chrono::seconds(12));
  }
  const auto single = wmfc::distributed_options_from_environment();
  EXPECT_EQ(single.world_size, 1);
  EXPECT_EQ(single.rank, 0);
  EXPECT_EQ(single.master_port, 29500);
}

TEST(Distributed, BadVariablesAreNamed) {
  {
    Environment env(Environment::Values{{"WORLD_SIZE", "2"}, {"RANK", "2"}});
    EXPECT_EQ(error_of([] { wmfc::distributed_options_from_environment(); }),
              "environment variable RANK: must be below WORLD_SIZE (2), got 2");
  }
  {
    Environment env(Environment::Values{{"WORLD_SIZE", "two"}});
    EXPECT_EQ(error_of([] { wmfc::distributed_options_from_environment(); }),
              "environment variable WORLD_SIZE: expected an integer, got 'two'");
  }
  {
    Environment env(Environment::Values{{"MASTER_PORT", "70000"}});
    EXPECT_EQ(error_of([] { wmfc::distributed_options_from_environment(); }),
              "environment variable MASTER_PORT: must be in [1, 65535], got 70000");
  }
}

TEST(Distributed, CollectivesSumBroadcastAndGather) {
  const int port = wmfc::free_local_port();
  std::vector<std::vector<std::string>> gathered(3);
  std::vector<std::thread> threads;
  std::vector<torch::Tensor> sums(3), broadcasts(3);
  for (int rank = 0; rank < 3; ++rank) {
    threads.emplace_back([&, rank] {
      wmfc::DistributedGroup group(rank_options(rank, 3, port));
      // Several buckets (a 64-byte cap) and two dtypes.
      auto a = torch::full({5, 3}, static_cast<float>(rank + 1));
      auto b = torch::arange(40, torch::kFloat32) * (rank + 1);
      auto c = torch::full({2}, 0.5 * rank, torch::kFloat64);
      group.all_reduce_sum({a, b, c}, 64);
      sums[static_cast<std::size_t>(rank)] = torch::cat({a.flatten(), b, c.to(torch::kFloat32)});
      // A channels-last tensor travels as a contiguous copy and lands in its own layout.
      auto w = torch::full({2, 3, 2, 2}, static_cast<float>(rank))
                   .contiguous(torch::MemoryFormat::ChannelsLast);
      if (rank == 0) w.copy_(torch::arange(24, torch::kFloat32).view({2, 3, 2, 2}));
      group.broadcast({w});
      broadcasts[static_cast<std::size_t>(rank)] = w;
      gathered[static_cast<std::size_t>(rank)] =
          group.gather_strings("from " + std::to_string(rank));
      EXPECT_EQ(group.broadcast_string(rank == 0 ? "hello" : ""), "hello");
      group.barrier();
    });
  }
  for (auto& t : threads)
    t.join();
  const auto expected = torch::cat(
      {torch::full({15}, 6.0f), torch::arange(40, torch::kFloat32) * 6, torch::full({2}, 1.5f)});
  for (const auto& s : sums)
    EXPECT_TRUE(torch::equal(s, expected));
  for (const auto& w : broadcasts) {
    EXPECT_TRUE(torch::equal(w, torch::arange(24, torch::kFloat32).view({2, 3, 2, 2})));
    EXPECT_TRUE(w.is_contiguous(torch::MemoryFormat::ChannelsLast));
  }
  EXPECT_EQ(gathered[0], (std::vector<std::string>{"from 0", "from 1", "from 2"}));
  EXPECT_TRUE(gathered[1].empty());
}

TEST(Distributed, MainFirstPassesRankZerosFailureOn) {
  const int port = wmfc::free_local_port();
  std::vector<std::string> errors(2);
  std::vector<std::thread> threads;
  for (int rank = 0; rank < 2; ++rank) {
    threads.emplace_back([&, rank] {
      wmfc::DistributedGroup group(rank_options(rank, 2, port));
      EXPECT_EQ(group.main_first([] { return std::string("ready"); }), "ready");
      errors[static_cast<std::size_t>(rank)] = error_of([&] {
        group.main_first([]() -> std::string { throw wmfc::DataError("runs/x: no manifest"); });
      });
    });
  }
  for (auto& t : threads)
    t.join();
  EXPECT_EQ(errors[0], "runs/x: no manifest");
  EXPECT_EQ(errors[1], "rank 1: rank 0 failed: runs/x: no manifest");
}

// A rank that leaves (here: its group is destroyed, closing its connections) fails the others'
// next collective with an error naming the operation, well within the timeout: no hang.
TEST(Distributed, ARankThatDiesFailsTheOthers) {
  const int port = wmfc::free_local_port();
  std::string error;
  double seconds = 0;
  std::thread survivor([&] {
    wmfc::DistributedGroup group(rank_options(0, 2, port, 5));
    group.barrier();
    const auto started = std::chrono::steady_clock::now();
    error = error_of([&] {
      group.all_reduce_sum({torch::ones({4})});
      group.all_reduce_sum({torch::ones({4})});
    });
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  });
  std::thread leaver([&] {
    wmfc::DistributedGroup group(rank_options(1, 2, port, 5));
    group.barrier();
  });
  leaver.join();
  survivor.join();
  EXPECT_NE(error.find("rank 0 of 2: all-reduce failed (another rank ended or did not answer "
                       "within 5 s)"),
            std::string::npos)
      << error;
  EXPECT_LT(seconds, 15.0);
}

TEST(Distributed, RendezvousWithoutTheOtherRanksTimesOut) {
  const int port = wmfc::free_local_port();
  const std::string error =
      error_of([&] { wmfc::DistributedGroup group(rank_options(0, 2, port, 1)); });
  EXPECT_EQ(error.rfind("rank 0 of 2: cannot join the process group at 127.0.0.1:" +
                            std::to_string(port) + " within 1 s: ",
                        0),
            0u)
      << error;
}

// Data-parallel processes on PyTorch's own distributed engine (c10d): a TCPStore rendezvous and a
// Gloo process group, configured from the environment exactly as torchrun sets it, so that a job
// started by torchrun, by a cluster's scheduler or by `wmfc launch` needs nothing else
// (docs/distributed.md).
#pragma once

#include <torch/torch.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace wmfc {

struct DistributedOptions {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  // How long the rendezvous and every collective wait for the other ranks before failing.
  std::chrono::milliseconds timeout{std::chrono::seconds(300)};
};

// torchrun's variables: WORLD_SIZE (unset: 1, a single process), RANK, LOCAL_RANK, MASTER_ADDR
// (default 127.0.0.1), MASTER_PORT (default 29500), and WMFC_DIST_TIMEOUT (seconds, default 300).
// ConfigError naming the variable for a value that is not a number or out of range
// (RANK must be in [0, WORLD_SIZE)).
DistributedOptions distributed_options_from_environment();

// One rank's membership of the group. Every rank must make the same calls in the same order (as
// with torch.distributed). A collective that fails — another rank died, or did not answer within
// the timeout — throws RuntimeError naming this rank and the operation.
class DistributedGroup {
 public:
  // Joins the group: rank 0 hosts the TCPStore at master_addr:master_port, every rank connects and
  // the Gloo group forms. Throws RuntimeError when the other ranks do not arrive within the
  // timeout.
  explicit DistributedGroup(const DistributedOptions& options);
  ~DistributedGroup();
  DistributedGroup(const DistributedGroup&) = delete;
  DistributedGroup& operator=(const DistributedGroup&) = delete;

  int rank() const { return options_.rank; }
  int size() const { return options_.world_size; }
  bool is_main() const { return options_.rank == 0; }
  const DistributedOptions& options() const { return options_; }

  // Overwrites `tensors` (contiguous CPU tensors, any shapes and float dtypes) with root's values.
  void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);
  // Replaces each tensor of `tensors` (contiguous CPU float32 tensors) by its sum over the ranks.
  // The tensors travel flattened in buckets of at most `bucket_bytes`, all in flight at once.
  void all_reduce_sum(const std::vector<torch::Tensor>& tensors,
                      std::int64_t bucket_bytes = std::int64_t{25} << 20);
  void barrier();

  // Root's `value` on every rank.
  std::string broadcast_string(const std::string& value, int root = 0);
  // Every rank's `value`, in rank order, on root; empty on the other ranks.
  std::vector<std::string> gather_strings(const std::string& value, int root = 0);

  // Runs `work` on rank 0 only, then lets the others go on: the result string of rank 0 is
  // returned on every rank. When `work` throws on rank 0, the other ranks throw a RuntimeError with
  // its message instead of waiting for the timeout.
  std::string main_first(const std::function<std::string()>& work);

 private:
  struct Impl;
  DistributedOptions options_;
  std::unique_ptr<Impl> impl_;
  std::int64_t sequence_ = 0;  // numbers the store keys of broadcast_string and gather_strings
};

// The process's group, like torch.distributed's default group: joined from the environment by the
// commands that run data-parallel (`wmfc train`, `wmfc tokenizer train`) when WORLD_SIZE > 1.
// Null in a single process.
std::shared_ptr<DistributedGroup> default_group();
// Joins the default group when the environment says WORLD_SIZE > 1 (once; later calls return the
// same group); null otherwise.
std::shared_ptr<DistributedGroup> join_default_group_from_environment();
// True in a single process and on rank 0.
bool is_main_process();
// Runs `work` on rank 0 of the default group, then on the other ranks (which wait for rank 0, and
// fail with its error when it fails): for work whose files the others then read, such as filling
// the latent cache. In a single process it just runs `work`.
void main_process_first(const std::function<void()>& work);

}  // namespace wmfc

// ProcessGroupGloo.hpp declares its class only when the build of LibTorch had Gloo, which
// Debian's has (the symbols are in libtorch_cpu); the header needs the macro to say so.
#define USE_C10D_GLOO 1

#include "core/distributed.h"

#include <spdlog/spdlog.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <cerrno>
#include <cstdlib>
#include <mutex>

#include "core/errors.h"

namespace wmfc {

namespace {

// An integer environment variable in [low, high], or `fallback` when unset.
long env_integer(const char* name, long fallback, long low, long high) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  errno = 0;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0') {
    throw ConfigError(std::string("environment variable ") + name + ": expected an integer, got '" +
                      text + "'");
  }
  if (value < low || value > high) {
    throw ConfigError(std::string("environment variable ") + name + ": must be in [" +
                      std::to_string(low) + ", " + std::to_string(high) + "], got " + text);
  }
  return value;
}

// The first line of a c10d error: its message without LibTorch's backtrace.
std::string first_line(const std::exception& error) {
  std::string text = error.what();
  if (const auto* c10_error = dynamic_cast<const c10::Error*>(&error)) {
    text = c10_error->what_without_backtrace();
  }
  const auto newline = text.find('\n');
  return newline == std::string::npos ? text : text.substr(0, newline);
}

std::vector<std::uint8_t> bytes_of(const std::string& text) {
  return {text.begin(), text.end()};
}

std::string text_of(const std::vector<std::uint8_t>& bytes) {
  return {bytes.begin(), bytes.end()};
}

bool is_loopback(const std::string& address) {
  return address == "localhost" || address.rfind("127.", 0) == 0 || address == "::1";
}

// rank 0's work in main_first: how long the other ranks wait for it (it may encode a data set).
constexpr std::chrono::hours kMainFirstWait{24};

std::mutex default_group_mutex;
std::shared_ptr<DistributedGroup> default_group_instance;

}  // namespace

DistributedOptions distributed_options_from_environment() {
  DistributedOptions options;
  options.world_size = static_cast<int>(env_integer("WORLD_SIZE", 1, 1, 65536));
  options.rank = static_cast<int>(env_integer("RANK", 0, 0, 65535));
  if (options.rank >= options.world_size) {
    throw ConfigError("environment variable RANK: must be below WORLD_SIZE (" +
                      std::to_string(options.world_size) + "), got " +
                      std::to_string(options.rank));
  }
  options.local_rank = static_cast<int>(env_integer("LOCAL_RANK", options.rank, 0, 65535));
  if (const char* addr = std::getenv("MASTER_ADDR"); addr != nullptr && *addr != '\0') {
    options.master_addr = addr;
  }
  options.master_port = static_cast<int>(env_integer("MASTER_PORT", 29500, 1, 65535));
  options.timeout = std::chrono::seconds(env_integer("WMFC_DIST_TIMEOUT", 300, 1, 86400));
  return options;
}

struct DistributedGroup::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

DistributedGroup::DistributedGroup(const DistributedOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  const std::string where = options.master_addr + ":" + std::to_string(options.master_port);
  const std::string who =
      "rank " + std::to_string(options.rank) + " of " + std::to_string(options.world_size);
  try {
    c10d::TCPStoreOptions store_options;
    store_options.port = static_cast<std::uint16_t>(options.master_port);
    store_options.isServer = options.rank == 0;
    store_options.numWorkers = static_cast<std::size_t>(options.world_size);
    store_options.waitWorkers = true;
    store_options.timeout = options.timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(options.master_addr, store_options);

    auto gloo_options = c10d::ProcessGroupGloo::Options::create(options.timeout);
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname) {
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    } else if (is_loopback(options.master_addr)) {
      gloo_options->devices.push_back(
          c10d::ProcessGroupGloo::createDeviceForHostname(options.master_addr));
    } else {
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, options.rank,
                                                               options.world_size, gloo_options);
  } catch (const std::exception& e) {
    throw RuntimeError(who + ": cannot join the process group at " + where + " within " +
                       std::to_string(options.timeout.count() / 1000) + " s: " + first_line(e));
  }
  spdlog::info("{} joined the Gloo process group at {}", who, where);
}

DistributedGroup::~DistributedGroup() = default;

namespace {

// Waits for `work`, turning c10d's error into one that names the rank and what failed.
void finish(const c10::intrusive_ptr<c10d::Work>& work, const DistributedOptions& options,
            const char* operation) {
  try {
    work->wait();
  } catch (const std::exception& e) {
    throw RuntimeError("rank " + std::to_string(options.rank) + " of " +
                       std::to_string(options.world_size) + ": " + operation +
                       " failed (another rank ended or did not answer within " +
                       std::to_string(options.timeout.count() / 1000) + " s): " + first_line(e));
  }
}

}  // namespace

void DistributedGroup::broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  c10d::BroadcastOptions broadcast_options;
  broadcast_options.rootRank = root;
  // Gloo sends dense, contiguous memory: a tensor in another layout (channels-last weights)
  // travels as a contiguous copy.
  std::vector<std::vector<at::Tensor>> sent;
  std::vector<c10::intrusive_ptr<c10d::Work>> works;
  try {
    for (const auto& tensor : tensors) {
      sent.push_back({tensor.is_contiguous() ? tensor : tensor.contiguous()});
      works.push_back(impl_->group->broadcast(sent.back(), broadcast_options));
    }
  } catch (const std::exception& e) {
    throw RuntimeError("rank " + std::to_string(rank()) + ": broadcast refused: " + first_line(e));
  }
  for (std::size_t i = 0; i < works.size(); ++i) {
    finish(works[i], options_, "broadcast");
    if (!sent[i].front().is_same(tensors[i])) tensors[i].copy_(sent[i].front());
  }
}

void DistributedGroup::all_reduce_sum(const std::vector<torch::Tensor>& tensors,
                                      std::int64_t bucket_bytes) {
  torch::NoGradGuard no_grad;
  struct Bucket {
    std::vector<torch::Tensor> members;
    std::vector<at::Tensor> flat;
    c10::intrusive_ptr<c10d::Work> work;
  };
  std::vector<Bucket> buckets;
  std::int64_t bytes = 0;
  for (const auto& tensor : tensors) {
    const std::int64_t size = tensor.numel() * static_cast<std::int64_t>(tensor.element_size());
    if (buckets.empty() || bytes + size > bucket_bytes ||
        buckets.back().members.front().scalar_type() != tensor.scalar_type()) {
      buckets.emplace_back();
      bytes = 0;
    }
    buckets.back().members.push_back(tensor);
    bytes += size;
  }
  try {
    for (auto& bucket : buckets) {
      std::vector<torch::Tensor> pieces;
      for (const auto& member : bucket.members)
        pieces.push_back(member.reshape({-1}));
      bucket.flat = {torch::cat(pieces)};
      bucket.work = impl_->group->allreduce(bucket.flat);
    }
  } catch (const std::exception& e) {
    throw RuntimeError("rank " + std::to_string(rank()) + ": all-reduce refused: " + first_line(e));
  }
  for (auto& bucket : buckets) {
    finish(bucket.work, options_, "all-reduce");
    std::int64_t offset = 0;
    for (auto& member : bucket.members) {
      member.copy_(bucket.flat.front().narrow(0, offset, member.numel()).view_as(member));
      offset += member.numel();
    }
  }
}

void DistributedGroup::barrier() {
  c10::intrusive_ptr<c10d::Work> work;
  try {
    work = impl_->group->barrier();
  } catch (const std::exception& e) {
    throw RuntimeError("rank " + std::to_string(rank()) + ": barrier refused: " + first_line(e));
  }
  finish(work, options_, "barrier");
}

std::string DistributedGroup::broadcast_string(const std::string& value, int root) {
  const std::string key = "wmfc/broadcast/" + std::to_string(sequence_++);
  try {
    if (rank() == root) {
      impl_->store->set(key, bytes_of(value));
      return value;
    }
    return text_of(impl_->store->get(key));
  } catch (const std::exception& e) {
    throw RuntimeError("rank " + std::to_string(rank()) + ": no word from rank " +
                       std::to_string(root) + " (it ended or did not answer): " + first_line(e));
  }
}

std::vector<std::string> DistributedGroup::gather_strings(const std::string& value, int root) {
  const std::string prefix = "wmfc/gather/" + std::to_string(sequence_++) + "/";
  std::vector<std::string> values;
  try {
    impl_->store->set(prefix + std::to_string(rank()), bytes_of(value));
    if (rank() != root) return values;
    for (int r = 0; r < size(); ++r)
      values.push_back(text_of(impl_->store->get(prefix + std::to_string(r))));
  } catch (const std::exception& e) {
    throw RuntimeError(
        "rank " + std::to_string(rank()) +
        ": gathering from every rank failed (a rank ended or did not answer): " + first_line(e));
  }
  return values;
}

std::string DistributedGroup::main_first(const std::function<std::string()>& work) {
  const std::string key = "wmfc/main_first/" + std::to_string(sequence_++);
  if (is_main()) {
    std::string result;
    try {
      result = work();
    } catch (const std::exception& e) {
      impl_->store->set(key, bytes_of("error " + std::string(e.what())));
      throw;
    }
    impl_->store->set(key, bytes_of("ok " + result));
    return result;
  }
  std::string answer;
  try {
    impl_->store->wait({key}, kMainFirstWait);
    answer = text_of(impl_->store->get(key));
  } catch (const std::exception& e) {
    throw RuntimeError("rank " + std::to_string(rank()) +
                       ": rank 0 ended before it finished its part: " + first_line(e));
  }
  if (answer.rfind("error ", 0) == 0) {
    throw RuntimeError("rank " + std::to_string(rank()) + ": rank 0 failed: " + answer.substr(6));
  }
  return answer.substr(3);
}

std::shared_ptr<DistributedGroup> default_group() {
  std::lock_guard<std::mutex> lock(default_group_mutex);
  return default_group_instance;
}

std::shared_ptr<DistributedGroup> join_default_group_from_environment() {
  std::lock_guard<std::mutex> lock(default_group_mutex);
  if (default_group_instance) return default_group_instance;
  const DistributedOptions options = distributed_options_from_environment();
  if (options.world_size == 1) return nullptr;
  default_group_instance = std::make_shared<DistributedGroup>(options);
  return default_group_instance;
}

bool is_main_process() {
  const auto group = default_group();
  return !group || group->is_main();
}

void main_process_first(const std::function<void()>& work) {
  const auto group = default_group();
  if (!group) {
    work();
    return;
  }
  group->main_first([&] {
    work();
    return std::string();
  });
  if (!group->is_main()) work();
}

}  // namespace wmfc

// A loopback job's ranks for the distributed tests (core/distributed.h), in one process.
#pragma once

#include <chrono>

#include "core/distributed.h"

namespace wmfc::test {

// One rank's options of a job of `world` ranks on 127.0.0.1:`port`.
inline wmfc::DistributedOptions rank_options(int rank, int world, int port, int timeout_s = 20) {
  wmfc::DistributedOptions o;
  o.rank = rank;
  o.world_size = world;
  o.master_port = port;
  o.timeout = std::chrono::seconds(timeout_s);
  return o;
}

}  // namespace wmfc::test

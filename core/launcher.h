// `wmfc launch`: starts the ranks of a data-parallel job on this machine with torchrun's
// environment (core/distributed.h), watches them and ends the job as one.
#pragma once

#include <string>
#include <vector>

namespace wmfc {

struct LaunchOptions {
  int nproc = 1;                          // ranks on this machine
  int nnodes = 1;                         // machines in the job
  int node_rank = 0;                      // this machine's place among them
  std::string master_addr = "127.0.0.1";  // where rank 0's TCPStore listens
  int master_port = 0;                    // 0: a free port (one machine only)
  int grace_seconds = 30;                 // after a rank failed: SIGTERM, then SIGKILL after this
};

// Runs `program` with `arguments` as nproc processes, setting in each WORLD_SIZE, RANK,
// LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT, GROUP_RANK. Each rank runs in its own
// process group and gets SIGTERM when the launcher dies; SIGINT and SIGTERM to the launcher are
// passed on to every rank, once. When a rank ends with an error (or a signal), the others get
// SIGTERM and, after grace_seconds, SIGKILL; the job's exit code is the first failing rank's (128 +
// signal for a signal), 0 when every rank succeeded. Throws UsageError for inconsistent options. A
// TCP port on 127.0.0.1 that nobody listens on now (the kernel's choice for port 0).
int free_local_port();

int launch_ranks(const LaunchOptions& options, const std::string& program,
                 const std::vector<std::string>& arguments);

}  // namespace wmfc

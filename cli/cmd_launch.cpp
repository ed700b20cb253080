// `wmfc launch --nproc N -- train --config experiments/success.yaml`: runs a wmfc command as N
// data-parallel ranks on this machine (core/launcher.h), as `torchrun --nproc-per-node N` would.
// On several machines: the same line on each, with --nnodes, --node-rank, --master-addr and
// --master-port (docs/distributed.md).
#include <unistd.h>

#include <climits>

#include "cli/commands.h"
#include "core/errors.h"
#include "core/launcher.h"

namespace wmfc::cli {

namespace {

// This binary, for the ranks to run.
std::string this_program() {
  char path[PATH_MAX];
  const ssize_t length = ::readlink("/proc/self/exe", path, sizeof(path) - 1);
  if (length <= 0) throw RuntimeError("launch: cannot find the wmfc binary (/proc/self/exe)");
  return std::string(path, static_cast<std::size_t>(length));
}

// The job's failure, with its failing rank's exit code as wmfc's own.
class RankFailed : public Error {
 public:
  RankFailed(const std::string& what, int code) : Error(what), code_(code) {}
  ExitCode exit_code() const override { return static_cast<ExitCode>(code_); }

 private:
  int code_;
};

}  // namespace

void add_launch_command(CLI::App& app, Registry& registry) {
  static LaunchOptions options;
  static std::vector<std::string> command;
  CLI::App* launch = registry.add(
      app, "launch",
      "run train, tokenizer train, encode, calibrate or eval as N data-parallel processes "
      "(torchrun's environment: WORLD_SIZE, RANK, LOCAL_RANK, MASTER_ADDR, MASTER_PORT)",
      [] {
        const int code = launch_ranks(options, this_program(), command);
        if (code != 0) {
          throw RankFailed("launch: the job failed (exit code " + std::to_string(code) + ")", code);
        }
      });
  launch->add_option("--nproc", options.nproc, "ranks on this machine")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  launch->add_option("--nnodes", options.nnodes, "machines in the job")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  launch->add_option("--node-rank", options.node_rank, "this machine's place, 0 … nnodes − 1")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  launch->add_option("--master-addr", options.master_addr, "address of the machine of rank 0")
      ->capture_default_str();
  launch
      ->add_option("--master-port", options.master_port,
                   "port of rank 0's rendezvous (0: a free one; required with --nnodes > 1)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  launch
      ->add_option("--grace", options.grace_seconds,
                   "seconds the other ranks get to stop after one failed, before SIGKILL")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  launch->add_option("command", command, "after `--`: the wmfc command each rank runs")->required();
}

}  // namespace wmfc::cli

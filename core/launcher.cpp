#include "core/launcher.h"

#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <thread>

#include "core/errors.h"

namespace wmfc {

namespace {

volatile std::sig_atomic_t launcher_signal = 0;

void remember_signal(int signal) {
  launcher_signal = signal;
}

// The exit code a shell would report for `status`.
int exit_code_of(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

std::string describe(int status) {
  if (WIFSIGNALED(status))
    return std::string("was killed by signal ") + strsignal(WTERMSIG(status));
  return "exited with code " + std::to_string(exit_code_of(status));
}

}  // namespace

int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw RuntimeError(std::string("launch: socket: ") + std::strerror(errno));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    throw RuntimeError("launch: cannot find a free port: " + reason);
  }
  ::close(fd);
  return ntohs(address.sin_port);
}

int launch_ranks(const LaunchOptions& options, const std::string& program,
                 const std::vector<std::string>& arguments) {
  if (options.nproc < 1)
    throw UsageError("launch --nproc: must be >= 1, got " + std::to_string(options.nproc));
  if (options.nnodes < 1)
    throw UsageError("launch --nnodes: must be >= 1, got " + std::to_string(options.nnodes));
  if (options.node_rank < 0 || options.node_rank >= options.nnodes) {
    throw UsageError("launch --node-rank: must be in [0, " + std::to_string(options.nnodes) +
                     "), got " + std::to_string(options.node_rank));
  }
  if (options.nnodes > 1 && options.master_port == 0) {
    throw UsageError("launch: with --nnodes > 1 every machine must name the same --master-port");
  }
  if (arguments.empty())
    throw UsageError("launch: no command given (wmfc launch --nproc N -- train …)");
  const int port = options.master_port != 0 ? options.master_port : free_local_port();
  const int world = options.nproc * options.nnodes;

  struct sigaction action {};
  action.sa_handler = remember_signal;
  sigemptyset(&action.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &action, &old_int);
  sigaction(SIGTERM, &action, &old_term);

  const pid_t launcher = ::getpid();
  std::vector<pid_t> pids(static_cast<std::size_t>(options.nproc), -1);
  for (int local = 0; local < options.nproc; ++local) {
    const int rank = options.node_rank * options.nproc + local;
    const pid_t pid = ::fork();
    if (pid < 0) throw RuntimeError(std::string("launch: fork: ") + std::strerror(errno));
    if (pid == 0) {
      // Each rank in its own process group, so that a Ctrl-C at the terminal reaches the
      // launcher alone, which passes it on once (a second SIGINT would make a rank exit without
      // saving); and a rank whose launcher dies gets SIGTERM instead of running on alone.
      ::setpgid(0, 0);
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != launcher) ::_exit(128 + SIGTERM);
      ::setenv("WORLD_SIZE", std::to_string(world).c_str(), 1);
      ::setenv("RANK", std::to_string(rank).c_str(), 1);
      ::setenv("LOCAL_RANK", std::to_string(local).c_str(), 1);
      ::setenv("LOCAL_WORLD_SIZE", std::to_string(options.nproc).c_str(), 1);
      ::setenv("GROUP_RANK", std::to_string(options.node_rank).c_str(), 1);
      ::setenv("MASTER_ADDR", options.master_addr.c_str(), 1);
      ::setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(program.c_str()));
      for (const auto& a : arguments)
        argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::signal(SIGINT, SIG_DFL);
      ::signal(SIGTERM, SIG_DFL);
      ::execv(program.c_str(), argv.data());
      std::fprintf(stderr, "wmfc launch: cannot run %s: %s\n", program.c_str(),
                   std::strerror(errno));
      ::_exit(127);
    }
    pids[static_cast<std::size_t>(local)] = pid;
  }
  spdlog::info("launch: {} rank(s) of {} on this machine, rendezvous at {}:{}", options.nproc,
               world, options.master_addr, port);

  int result = 0;
  int running = options.nproc;
  bool stopping = false;
  std::chrono::steady_clock::time_point kill_at{};
  auto signal_all = [&](int signal) {
    for (const pid_t pid : pids) {
      if (pid > 0) ::kill(pid, signal);
    }
  };
  while (running > 0) {
    if (launcher_signal != 0) {
      const int signal = launcher_signal;
      launcher_signal = 0;
      spdlog::warn("launch: {} received, passing it on to every rank", strsignal(signal));
      signal_all(signal);
    }
    int status = 0;
    const pid_t done = ::waitpid(-1, &status, WNOHANG);
    if (done > 0) {
      for (std::size_t local = 0; local < pids.size(); ++local) {
        if (pids[local] != done) continue;
        pids[local] = -1;
        --running;
        const int code = exit_code_of(status);
        const int rank = options.node_rank * options.nproc + static_cast<int>(local);
        if (code != 0 && result == 0) {
          result = code;
          spdlog::error("launch: rank {} (pid {}) {}; stopping the other ranks", rank, done,
                        describe(status));
        }
      }
      if (result != 0 && !stopping && running > 0) {
        stopping = true;
        signal_all(SIGTERM);
        kill_at = std::chrono::steady_clock::now() + std::chrono::seconds(options.grace_seconds);
      }
      continue;
    }
    if (done < 0 && errno != EINTR) break;
    if (stopping && std::chrono::steady_clock::now() >= kill_at) {
      spdlog::error("launch: ranks still running {} s after SIGTERM: SIGKILL",
                    options.grace_seconds);
      signal_all(SIGKILL);
      stopping = false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  return result;
}

}  // namespace wmfc

// Starts the built `wmfc` binary (or another program, such as a test-side server) as a child
// process with its own stdin, stdout and stderr, for tests that talk to it while it runs (monitor
// fed through a pipe, serve over HTTP, monitor reading a stream) or signal it.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace wmfc::test {

struct Child {
  pid_t pid = -1;
  std::filesystem::path out, err;  // where its stdout and stderr go
};

// Starts `argv` (argv[0] a path to an executable). `stdin_fd` < 0: /dev/null. The child's copy of
// stdin_fd is its stdin; the caller keeps its own.
inline Child spawn(std::vector<std::string> argv_text, int stdin_fd,
                   const std::filesystem::path& out, const std::filesystem::path& err) {
  Child child{-1, out, err};
  std::vector<char*> argv;
  for (auto& a : argv_text)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  child.pid = ::fork();
  if (child.pid == 0) {
    const int in = stdin_fd >= 0 ? stdin_fd : ::open("/dev/null", O_RDONLY);
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(in, STDIN_FILENO);
    ::dup2(o, STDOUT_FILENO);
    ::dup2(e, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return child;
}

// The built `wmfc` binary with `arguments`, as spawn.
inline Child spawn_wmfc(const std::vector<std::string>& arguments, int stdin_fd,
                        const std::filesystem::path& out, const std::filesystem::path& err) {
  std::vector<std::string> argv{WMFC_BINARY};
  argv.insert(argv.end(), arguments.begin(), arguments.end());
  return spawn(std::move(argv), stdin_fd, out, err);
}

// Polls `done` every 20 ms for up to `seconds`.
inline bool wait_until(const std::function<bool()>& done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

// The child's exit code; -1 when it did not exit within `seconds` (it is then killed) or died of
// a signal.
inline int wait_exit(const Child& child, double seconds) {
  int status = 0;
  const bool exited =
      wait_until([&] { return ::waitpid(child.pid, &status, WNOHANG) == child.pid; }, seconds);
  if (!exited) {
    ::kill(child.pid, SIGKILL);
    ::waitpid(child.pid, &status, 0);
    return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Runs a shell command; its stdout (stderr stays with the test's).
inline std::string shell_output(const std::string& command, int* exit_code = nullptr) {
  std::string output;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return output;
  char buffer[4096];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0)
    output.append(buffer, n);
  const int status = ::pclose(pipe);
  if (exit_code) *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return output;
}

}  // namespace wmfc::test

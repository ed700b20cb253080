#include "core/interrupt.h"

#include <unistd.h>
#include <atomic>
#include <csignal>

namespace wmfc {
namespace {
std::atomic<int> g_signals{0};

extern "C" void on_stop_signal(int signal) {
  if (g_signals.fetch_add(1) >= 1) {
    // Second signal: the user insists. _exit is async-signal-safe.
    ::_exit(128 + signal);
  }
}
}  // namespace

void install_stop_signals() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool stop_signal_received() {
  return g_signals.load() > 0;
}
void raise_stop_signal() {
  g_signals.store(1);
}
void clear_stop_signal() {
  g_signals.store(0);
}

}  // namespace wmfc

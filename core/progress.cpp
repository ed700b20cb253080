#include "core/progress.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>

namespace wmfc {
namespace {
std::atomic<bool> g_enabled{true};
constexpr double kPlainInterval = 5.0;     // seconds between plain log lines
constexpr double kTerminalInterval = 0.1;  // seconds between bar redraws

std::string format_duration(double seconds) {
  if (seconds < 0 || seconds > 1e7) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  char buffer[32];
  if (s >= 3600) {
    std::snprintf(buffer, sizeof(buffer), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%02ld:%02ld", s / 60, s % 60);
  }
  return buffer;
}
}  // namespace

void Progress::set_enabled(bool enabled) {
  g_enabled = enabled;
}

Progress::Progress(std::string label, std::int64_t total, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      terminal_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() {
  finish();
}

void Progress::advance(std::int64_t n) {
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  if (since >= (terminal_ ? kTerminalInterval : kPlainInterval)) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::set_suffix(std::string suffix) {
  suffix_ = std::move(suffix);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final_line) {
  if (!g_enabled) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done_ / elapsed : 0.0;
  char counts[160];
  if (total_ > 0) {
    const double eta = rate > 0 ? (total_ - done_) / rate : -1;
    std::snprintf(counts, sizeof(counts), "%lld/%lld %s [%s<%s, %.1f %s/s]",
                  static_cast<long long>(done_), static_cast<long long>(total_), unit_.c_str(),
                  format_duration(elapsed).c_str(), format_duration(eta).c_str(), rate,
                  unit_.c_str());
  } else {
    std::snprintf(counts, sizeof(counts), "%lld %s [%s, %.1f %s/s]", static_cast<long long>(done_),
                  unit_.c_str(), format_duration(elapsed).c_str(), rate, unit_.c_str());
  }
  const std::string suffix = suffix_.empty() ? "" : " " + suffix_;
  if (terminal_) {
    std::string bar;
    if (total_ > 0) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(kWidth * std::min<double>(1.0, double(done_) / total_));
      bar = "|" + std::string(filled, '#') + std::string(kWidth - filled, ' ') + "| ";
    }
    std::fprintf(stderr, "\r\033[2K%s %s%s%s%s", label_.c_str(), bar.c_str(), counts,
                 suffix.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s %s%s\n", label_.c_str(), counts, suffix.c_str());
  }
  std::fflush(stderr);
}

}  // namespace wmfc

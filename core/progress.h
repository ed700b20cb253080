// Progress reporting for long work: a bar with rate and ETA when stderr is a terminal,
// otherwise a plain line every few seconds (and one at the end).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace wmfc {

class Progress {
 public:
  // `total` = 0 when unknown. `unit` names what is counted ("frames", "pairs").
  Progress(std::string label, std::int64_t total, std::string unit = "it");
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(std::int64_t n = 1);
  // Text shown after the counters, e.g. "loss 0.0123".
  void set_suffix(std::string suffix);
  // Draws the final state and ends the line. Called by the destructor if not called before.
  void finish();

  // Suppresses all progress output (--quiet).
  static void set_enabled(bool enabled);

 private:
  void draw(bool final_line);
  std::string label_;
  std::string unit_;
  std::string suffix_;
  std::int64_t total_;
  std::int64_t done_ = 0;
  bool finished_ = false;
  bool terminal_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace wmfc

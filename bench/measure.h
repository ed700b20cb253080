// What every `wmfc bench` measurement is made of: wall and CPU time of repeated calls, medians,
// parameter counts and frame sizes.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <vector>

namespace wmfc::bench {

struct Timing {
  double best_ms = 0;    // fastest timed call, wall time
  double median_ms = 0;  // upper median of the timed calls, wall time
  double cpu_ms = 0;     // median process CPU time (all threads): the work, on a shared machine
};

// One untimed warm-up call, then `repeats` (>= 1) timed ones.
Timing time_calls(int repeats, const std::function<void()>& call);

// The upper median v[n/2] of the sorted `values` (not empty).
double upper_median(std::vector<double> values);

// Number of scalar parameters of `module` and its submodules.
std::int64_t parameter_count(const torch::nn::Module& module);

// A frame size in pixels.
struct FrameSize {
  std::int64_t width = 256;
  std::int64_t height = 144;
};

}  // namespace wmfc::bench

#include "bench/measure.h"

#include <algorithm>
#include <chrono>
#include <ctime>

namespace wmfc::bench {

Timing time_calls(int repeats, const std::function<void()>& call) {
  call();
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const std::clock_t cpu_start = std::clock();
    const auto start = std::chrono::steady_clock::now();
    call();
    wall.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    cpu.push_back(1e3 * static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC);
  }
  const double best = *std::min_element(wall.begin(), wall.end());
  return {best, upper_median(wall), upper_median(cpu)};
}

double upper_median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

std::int64_t parameter_count(const torch::nn::Module& module) {
  std::int64_t n = 0;
  for (const auto& p : module.parameters())
    n += p.numel();
  return n;
}

}  // namespace wmfc::bench

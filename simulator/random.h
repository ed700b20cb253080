// Seeded random numbers for the simulator. Everything the simulator draws comes from an `Rng`
// whose seed is derived from the global seed and the video index, so a video's content does not
// depend on thread scheduling, the order videos are rendered in, or the standard library (the
// distributions are implemented here rather than taken from <random>, whose output differs
// between implementations).
#pragma once

#include <cstdint>
#include <vector>

namespace wmfc::synth {

// SplitMix64 finaliser: a bijective 64-bit mix, used to derive independent seeds.
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b);

// xoshiro256** (Blackman & Vigna 2018), seeded through SplitMix64.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);

  std::uint64_t next();
  double uniform();                                   // [0, 1)
  double uniform(double lo, double hi);               // [lo, hi)
  int integer(int lo, int hi);                        // [lo, hi], inclusive
  double normal(double mean = 0.0, double sd = 1.0);  // Box-Muller
  bool chance(double p);                              // true with probability p
  double sign();                                      // -1 or +1
  // An independent stream, e.g. one per scene component, so adding draws to one component does
  // not shift the draws of another.
  Rng fork(std::uint64_t stream);
  // Picks one element uniformly.
  template <class T>
  const T& pick(const std::vector<T>& items) {
    return items[static_cast<std::size_t>(integer(0, static_cast<int>(items.size()) - 1))];
  }

 private:
  std::uint64_t s_[4];
};

}  // namespace wmfc::synth

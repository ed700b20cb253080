// A one-video render request for the simulator's tests.
#pragma once

#include <cstdint>

#include "simulator/renderer.h"

namespace wmfc::synth::testing {

inline VideoSpec video_spec(Scenario s, std::uint64_t seed, double severity = 0.3) {
  VideoSpec v;
  v.id = "t";
  v.scenario = s;
  v.seed = seed;
  v.severity = severity;
  return v;
}

}  // namespace wmfc::synth::testing

// Short names of the two model classes for the eval tests.
#pragma once

#include "core/manifest.h"

namespace wmfc::testing {

inline constexpr VideoClass kS = VideoClass::kSuccess;
inline constexpr VideoClass kF = VideoClass::kFailure;

}  // namespace wmfc::testing

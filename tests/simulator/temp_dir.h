// The shared temporary folder of the tests, in the simulator tests' namespace.
#pragma once

#include "tests/core/test_util.h"

namespace wmfc::synth::testing {

using wmfc::test::TempDir;

}  // namespace wmfc::synth::testing

// Helpers shared by the calibration and eval tests.
#pragma once

#include "tests/core/test_util.h"

namespace wmfc::testing {

using wmfc::test::error_of;
using wmfc::test::TempDir;

}  // namespace wmfc::testing

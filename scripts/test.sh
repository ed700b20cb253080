#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (unit + integration).
#   ./scripts/test.sh                 everything
#   ./scripts/test.sh -L unit         only the fast unit tests (any ctest arguments work)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh"
cd "${WMFC_BUILD_DIR:-$root/build}"
ctest --output-on-failure --parallel "${WMFC_TEST_JOBS:-$(nproc)}" "$@"

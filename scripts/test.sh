#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (unit + integration).
#   ./scripts/test.sh                 everything
#   ./scripts/test.sh -L unit         only the fast unit tests (any ctest arguments work)
#   ./scripts/test.sh --sanitize      everything, built with AddressSanitizer + UBSan (gcc) in
#                                     build-sanitize/ (or $WMFC_BUILD_DIR); slower, not in CI
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
configure=()
if [[ ${1:-} == --sanitize ]]; then
  shift
  export WMFC_BUILD_DIR=${WMFC_BUILD_DIR:-$root/build-sanitize}
  configure=(-DWMFC_SANITIZE=address,undefined)
  # Undefined behaviour fails the test that hit it.
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
fi
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh" "${configure[@]}"
cd "${WMFC_BUILD_DIR:-$root/build}"
ctest --output-on-failure --parallel "${WMFC_TEST_JOBS:-$(nproc)}" "$@"

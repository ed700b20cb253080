#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (unit + integration).
#   ./scripts/test.sh                 everything
#   ./scripts/test.sh -L unit         only the fast unit tests (any ctest arguments work)
#   ./scripts/test.sh --sanitize      everything, built with AddressSanitizer + UBSan (gcc) in
#                                     build-sanitize/ (or $WMFC_BUILD_DIR); slower, not in CI
#   ./scripts/test.sh --tsan          the tests of wmfc's own threads (the worker pool of the
#                                     parallel scoring, the trainer's loader, the data-parallel
#                                     group, the HTTP worker queue, the synth workers), built with
#                                     ThreadSanitizer in build-tsan/; not in CI
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
configure=()
if [[ ${1:-} == --tsan ]]; then
  shift
  export WMFC_BUILD_DIR=${WMFC_BUILD_DIR:-$root/build-tsan}
  export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tests/tsan.supp}
  # One LibTorch thread: its OpenMP pool (libgomp) is not instrumented, and TSan would report its
  # own synchronisation as races. wmfc's threads are what is tested.
  export OMP_NUM_THREADS=1
  "$root/scripts/install_deps.sh"
  "$root/scripts/build.sh" -DWMFC_SANITIZE=thread -DCMAKE_BUILD_TYPE=RelWithDebInfo
  cd "$WMFC_BUILD_DIR"
  ctest --output-on-failure --parallel "${WMFC_TEST_JOBS:-$(nproc)}" \
    -R "ParallelForEach|BatchLoader|Trainer|Distributed|Serve|Synth" -LE integration "$@"
  exit
fi
if [[ ${1:-} == --sanitize ]]; then
  shift
  export WMFC_BUILD_DIR=${WMFC_BUILD_DIR:-$root/build-sanitize}
  configure=(-DWMFC_SANITIZE=address,undefined)
  # Undefined behaviour fails the test that hit it.
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
  export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/lsan.supp:print_suppressions=0}
fi
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh" "${configure[@]}"
cd "${WMFC_BUILD_DIR:-$root/build}"
ctest --output-on-failure --parallel "${WMFC_TEST_JOBS:-$(nproc)}" "$@"

#!/usr/bin/env bash
# Configures (once) and incrementally builds wmfc into build/ (or $WMFC_BUILD_DIR).
# Extra arguments go to CMake at configure time, e.g. -DWMFC_SANITIZE=address,undefined.
# WMFC_TARGET builds one target only (reproduce.sh: `wmfc`, not the test binaries).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${WMFC_BUILD_DIR:-$root/build}
jobs=${WMFC_JOBS:-$(nproc)}

if [[ ! -f "$build/CMakeCache.txt" || $# -gt 0 ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
fi
cmake --build "$build" --parallel "$jobs" ${WMFC_TARGET:+--target "$WMFC_TARGET"}

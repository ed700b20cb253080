#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan in every wmfc library) into
# build-fuzz/ and runs them (docs/reliability.md).
#   scripts/fuzz.sh                      every target, 60 s each
#   scripts/fuzz.sh fuzz_config 1800     one target for 30 minutes
#   scripts/fuzz.sh all 600              every target, 10 minutes each
#   scripts/fuzz.sh --build              only build them
# Environment: WMFC_FUZZ_BUILD_DIR (default build-fuzz), WMFC_JOBS (build jobs, default nproc),
# WMFC_FUZZ_RUNS (also stop each target after this many inputs, when that comes before SECONDS:
# WMFC_FUZZ_RUNS=1000000 scripts/fuzz.sh all 1800 runs the campaign of docs/reliability.md),
# WMFC_FUZZ_NO_BUILD=1 (run the targets already in the build folder, as they are).
# The working corpus grows in build-fuzz/corpus/<target> (seeded from fuzz/corpus/<target>); a
# crashing input is written to build-fuzz/findings/<target>/, the log to build-fuzz/logs/.
# One summary line per target on stdout; the exit code is 1 when any target found something.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${WMFC_FUZZ_BUILD_DIR:-$root/build-fuzz}
jobs=${WMFC_JOBS:-$(nproc)}
targets=(fuzz_config fuzz_manifest fuzz_bands fuzz_latent_file fuzz_truth_csv fuzz_photo_csv
         fuzz_raw_frames fuzz_http fuzz_checkpoint fuzz_mcap)

only_build=0
selected=all
if [[ ${1:-} == --build ]]; then
  only_build=1
  shift
elif [[ $# -gt 0 ]]; then
  selected=$1
  shift
fi
seconds=${1:-60}
if [[ $selected != all ]]; then
  if [[ " ${targets[*]} " != *" $selected "* ]]; then
    echo "fuzz.sh: no target '$selected' (targets: ${targets[*]})" >&2
    exit 2
  fi
  targets=("$selected")
fi

"$root/scripts/install_deps.sh" --fuzz
if [[ -z ${WMFC_FUZZ_NO_BUILD:-} ]]; then
  if [[ ! -f "$build/CMakeCache.txt" ]]; then
    cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++-14 \
      -DWMFC_FUZZ=ON -DWMFC_BUILD_TESTS=OFF >/dev/null
  fi
  cmake --build "$build" --parallel "$jobs" --target "${targets[@]}"
fi
((only_build)) && exit 0

# Leaks and undefined behaviour are findings; LibTorch keeps to one thread so that a target
# uses one core.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export OMP_NUM_THREADS=1
status=0
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t
  findings=$build/findings/$t
  log=$build/logs/$t.log
  mkdir -p "$corpus" "$findings" "$(dirname "$log")"
  args=(-timeout=30 -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$findings/")
  if [[ -f $root/fuzz/dict/$t.dict ]]; then args+=(-dict="$root/fuzz/dict/$t.dict"); fi
  args+=(-max_total_time="$seconds")
  if [[ -n ${WMFC_FUZZ_RUNS:-} ]]; then args+=(-runs="$WMFC_FUZZ_RUNS"); fi
  start=$(date +%s)
  rc=0
  "$build/fuzz/$t" "${args[@]}" "$corpus" "$root/fuzz/corpus/$t" >"$log" 2>&1 || rc=$?
  elapsed=$(($(date +%s) - start))
  stat() { awk -v k="stat::$1:" '$1 == k { v = $2 } END { print v }' "$log"; }
  execs=$(stat number_of_executed_units)
  rate=$(stat average_exec_per_sec)
  rss=$(stat peak_rss_mb)
  found=$(find "$findings" -type f | wc -l)
  printf '%-18s %10s execs %6ss %7s exec/s  peak %5s MB  corpus %5s  findings %s  rc %s\n' \
    "$t" "${execs:-?}" "$elapsed" "${rate:-?}" "${rss:-?}" "$(ls "$corpus" | wc -l)" "$found" "$rc"
  [[ $rc -eq 0 && $found -eq 0 ]] || status=1
done
exit $status

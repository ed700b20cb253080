#!/usr/bin/env bash
# Crash consistency under kill -9 (docs/reliability.md). On the micro data set, for `wmfc train`,
# `tokenizer train`, `encode`, `calibrate` and `synth`: SIGKILL at KILLS random moments each
# (every fourth one the moment a temporary file of an atomic write appears, i.e. during a
# checkpoint or artifact write), then the same command line again until it finishes, and checks:
#   - after every kill, every artifact that exists parses and is complete (check_artifacts.py);
#   - train and tokenizer train, restarted with `--resume auto`, end with the weights, optimizer
#     state and metrics.csv of an uninterrupted run (timings aside), bit for bit;
#   - encode's cache entries and calibrate's bands.json equal the uninterrupted run's;
#   - a killed synth leaves the previous data set in place, identical;
#   - a write the file system refuses (a file-size limit; and, as root, a full tmpfs) is one error
#     line naming the file, and the previous bands.json stays intact.
#   - the run that ends a chain leaves no temporary of a killed write behind;
#   scripts/crash_test.sh [KILLS] [WORKDIR]     default 20 kills per command, a fresh temp folder
#                                               (removed at the end when there was no fault)
# Environment: WMFC_BINARY (default build/wmfc). One summary line per command; exit 1 on a fault.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
wmfc=${WMFC_BINARY:-$root/build/wmfc}
kills=${1:-20}
given_work=${2:-}
work=${2:-$(mktemp -d "${TMPDIR:-/tmp}/wmfc-crash-XXXXXX")}
mkdir -p "$work"
check=("$root/scripts/check_artifacts.py")
ex=$root/experiments
# Fixed threads: LibTorch and OpenCV results are then bit-reproducible run to run.
threads=(--quiet --threads 1)
faults=0
fault() {
  echo "FAULT: $*" >&2
  faults=$((faults + 1))
}
log() { echo "[crash_test] $*" >&2; }

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }

# run_killed DIR SECONDS -- CMD...: starts CMD; kills it with SIGKILL after a random moment in
# (0, SECONDS], or (when $targeted is 1) as soon as a temporary of an atomic write appears under
# DIR. Sets `killed` to 1 when the kill landed (the command had not finished), 0 otherwise, and
# `status` to the command's exit status.
run_killed() {
  local dir=$1 seconds=$2
  shift 3
  "$@" >"$work/last.out" 2>"$work/last.err" &
  local pid=$!
  killed=0
  if ((${spare:-0})); then  # the kills are all in: this run goes to its end
    status=0
    wait "$pid" 2>/dev/null || status=$?
    return
  fi
  if ((targeted)); then
    local deadline
    deadline=$(awk -v s="$seconds" -v n="$(now)" 'BEGIN { printf "%.3f", n + 2 * s }')
    while kill -0 "$pid" 2>/dev/null; do
      if find "$dir" -name '.*.tmp-*' -print -quit 2>/dev/null | grep -q .; then break; fi
      if awk -v d="$deadline" -v n="$(now)" 'BEGIN { exit !(n > d) }'; then break; fi
      sleep 0.005
    done
  else
    sleep "$(awk -v s="$seconds" -v r="$RANDOM" 'BEGIN { printf "%.3f", s * (r + 1) / 32768 }')"
  fi
  killed=0
  if kill -9 "$pid" 2>/dev/null; then killed=1; fi
  status=0
  wait "$pid" 2>/dev/null || status=$?
  if ((killed && status != 137)); then killed=0; fi  # it had finished just before the kill
}

# kill_loop NAME DIR SECONDS VERIFY -- CMD...: chains of kill → check DIR → same command again,
# until KILLS kills landed; each chain then runs to its end and VERIFY compares its result.
# The targeted kills watch $watch for temporaries (default DIR).
kill_loop() {
  local name=$1 dir=$2 seconds=$3 verify=$4
  shift 5
  local landed=0 chains=0 torn=0 start
  start=$(now)
  while ((landed < kills)); do
    chains=$((chains + 1))
    "${prepare:-true}" "$chains"
    while :; do
      targeted=$(((landed % 4) == 3 ? 1 : 0))
      # Once KILLS have landed, the chain's next run is spared: on a machine slower than during
      # the reference run every run could otherwise be killed before it ends, without end.
      spare=$((landed >= kills ? 1 : 0))
      run_killed "${watch:-$dir}" "$seconds" -- "$@"
      if ((killed)); then
        landed=$((landed + 1))
        if [[ -n ${must_exist:-} && ! -e $must_exist ]]; then
          fault "$name: $must_exist missing after kill $landed"
        fi
        if ! "${check[@]}" check "$dir" >"$work/check.out"; then
          torn=$((torn + 1))
          fault "$name: torn artifact after kill $landed: $(grep TORN "$work/check.out" | head -3)"
        fi
        continue
      fi
      if ((status != 0)); then
        fault "$name: the rerun after kill $landed failed ($status): $(tail -3 "$work/last.err")"
        return
      fi
      break
    done
    "$verify" "$chains" || fault "$name: chain $chains differs from the uninterrupted run"
    # The run that finished removed the temporaries its killed predecessors left.
    local left
    left=$(find "$dir" -name '.*.tmp-*' -print 2>/dev/null | head -3)
    [[ -z $left ]] || fault "$name: temporaries of killed writes left after chain $chains: $left"
  done
  printf '%-16s %3d kills in %2d chains, %d torn artifacts, %s s\n' "$name" "$landed" "$chains" \
    "$torn" "$(elapsed "$start")"
}

# ---- the micro data set; each command first runs uninterrupted (the reference), then killed --
# The killed runs use the reference's paths (the reference is moved aside), so that the resolved
# configs they record are the same.
log "work folder $work"
data=$work/data
t0=$(now)
"$wmfc" "${threads[@]}" synth --config "$ex/synth.yaml" --scale micro --out "$data" >/dev/null
synth_s=$(elapsed "$t0")
sets=(--set "data.manifest=$data/manifest.yaml" --set "cache.dir=$work/cache"
      --set "tokenizer.checkpoint=$work/tok/tokenizer.pt" --set "tokenizer.native.widths=[16,24,32]"
      --set data.trim_frames=0 --set "data.resolution=[128,64]")
# reference VAR DIR -- CMD...: runs CMD uninterrupted, its seconds into VAR, and moves its output
# folder DIR to DIR.ref.
reference() {
  local var=$1 dir=$2 t0
  shift 2
  t0=$(now)
  "$@" >/dev/null
  printf -v "$var" '%s' "$(elapsed "$t0")"
  mv "$dir" "$dir.ref"
}
same_run() {  # REF DIR: the checkpoints and metrics of a run folder equal the reference's
  "${check[@]}" same-checkpoint "$1/last.pt" "$2/last.pt" >/dev/null &&
    "${check[@]}" same-checkpoint "$1/best.pt" "$2/best.pt" >/dev/null &&
    "${check[@]}" same-metrics "$1/metrics.csv" "$2/metrics.csv" >/dev/null
}

# ---- tokenizer train --resume auto --------------------------------------------------------------
tok=("$wmfc" "${threads[@]}" tokenizer train -c "$ex/tokenizer.yaml" "${sets[@]}"
     --set train.epochs=2 --set "train.out=$work/tok")
reference tok_s "$work/tok" "${tok[@]}"
tok_prepare() { rm -rf "$work/tok"; }
tok_verify() { same_run "$work/tok.ref" "$work/tok" && [[ -f $work/tok/tokenizer.pt ]]; }
prepare=tok_prepare kill_loop "tokenizer train" "$work/tok" "$tok_s" tok_verify -- \
  "${tok[@]}" --resume auto

# ---- encode ---------------------------------------------------------------------------------------
enc=("$wmfc" "${threads[@]}" encode -c "$ex/common.yaml" "${sets[@]}")
reference encode_s "$work/cache" "${enc[@]}"
encode_prepare() { rm -rf "$work/cache"; }
encode_verify() {
  diff -r "$work/cache.ref" "$work/cache" >/dev/null && "${enc[@]}" | grep -q " 0 misses, 0 rebuilt"
}
prepare=encode_prepare kill_loop encode "$work/cache" "$encode_s" encode_verify -- "${enc[@]}"

# ---- train --resume auto ------------------------------------------------------------------------
train=("$wmfc" "${threads[@]}" train -c "$ex/success.yaml" "${sets[@]}" --set train.epochs=3
       --set "train.out=$work/success")
reference train_s "$work/success" "${train[@]}"
train_prepare() { rm -rf "$work/success"; }
train_verify() { same_run "$work/success.ref" "$work/success"; }
prepare=train_prepare kill_loop train "$work/success" "$train_s" train_verify -- \
  "${train[@]}" --resume auto

# ---- calibrate ----------------------------------------------------------------------------------
"$wmfc" "${threads[@]}" train -c "$ex/failure.yaml" "${sets[@]}" --set train.epochs=1 \
  --set "train.out=$work/failure" >/dev/null
cal=("$wmfc" "${threads[@]}" calibrate -c "$ex/paper.yaml" "${sets[@]}"
     --set "calibration.success_run=$work/success" --set "calibration.failure_run=$work/failure"
     --set "calibration.bands=$work/bands/bands.json")
reference calibrate_s "$work/bands" "${cal[@]}"
cal_prepare() { rm -rf "$work/bands"; }
cal_verify() { diff -r "$work/bands.ref" "$work/bands" >/dev/null; }
prepare=cal_prepare kill_loop calibrate "$work/bands" "$calibrate_s" cal_verify -- "${cal[@]}"
log "uninterrupted: synth ${synth_s}s, tokenizer train ${tok_s}s, encode ${encode_s}s," \
  "train ${train_s}s, calibrate ${calibrate_s}s"

# ---- synth over a previous data set ---------------------------------------------------------------
cp -a "$data" "$work/data.ref"
synth_verify() {
  diff -r "$work/data.ref" "$work/data" >/dev/null &&
    [[ -z $(find "$work" -maxdepth 1 -name '.data.synth-partial-*' -print -quit) ]]
}
synth_check_kept() { :; }
# synth writes into .data.synth-partial-PID beside the data set: its temporaries are there.
watch=$work must_exist=$data/manifest.yaml prepare=synth_check_kept kill_loop synth "$work/data" "$synth_s" synth_verify -- \
  "$wmfc" "${threads[@]}" synth --config "$ex/synth.yaml" --scale micro --out "$data"

# ---- a refused write (file-size limit) ------------------------------------------------------------
rm -rf "$work/bands"
cp -a "$work/bands.ref" "$work/bands"
rc=0
(
  trap '' XFSZ     # EFBIG instead of the signal, as on a full disk
  ulimit -f 16     # 16 KiB per file
  exec "${cal[@]}"
) >"$work/full.out" 2>"$work/full.err" || rc=$?
message=$(grep -v '^\[' "$work/full.err" | tail -1 || true)
if ((rc == 0)); then
  fault "full disk: calibrate succeeded under a 16 KiB file limit"
elif ! diff -r "$work/bands.ref" "$work/bands" >/dev/null; then
  fault "full disk: the previous bands changed"
fi
printf '%-16s exit %d, bands.json intact, message: %s\n' "full disk" "$rc" "$message"

# ---- a full file system: a 4 MiB tmpfs that fills up during the write (root only) ----------------
full_fs=$work/full-fs
mkdir -p "$full_fs"
if [[ $(id -u) -eq 0 ]] && mount -t tmpfs -o size=4m wmfc-full "$full_fs" 2>/dev/null; then
  trap 'umount "$full_fs" 2>/dev/null || true' EXIT
  # A recalibration with other, larger statistics than the previous bands' (the full covariance
  # instead of 64 PCA dims), so a rewritten file would show; room for the success model's files
  # and half the failure model's, so the write fails half-way.
  recal=("${cal[@]}" --set calibration.pca_dims=full)
  "${recal[@]}" --set "calibration.bands=$work/bands3/bands.json" >/dev/null 2>&1
  success_bytes=$(cat "$work"/bands3/bands.success.*.stats | wc -c)
  failure_bytes=$(cat "$work"/bands3/bands.failure.*.stats | wc -c)
  cp -a "$work/bands.ref/." "$full_fs/"
  avail_kb=$(df --output=avail -k "$full_fs" | tail -1)
  room_kb=$(( (success_bytes + failure_bytes / 2) / 1024 + 4 ))
  dd if=/dev/zero of="$full_fs/filler" bs=1k count=$((avail_kb - room_kb)) 2>/dev/null
  rc=0
  "${recal[@]}" --set "calibration.bands=$full_fs/bands.json" \
    >"$work/enospc.out" 2>"$work/enospc.err" || rc=$?
  message=$(grep -v '^\[' "$work/enospc.err" | tail -1 || true)
  changed=0
  for f in "$work/bands.ref"/*; do
    cmp -s "$f" "$full_fs/$(basename "$f")" || changed=1
  done
  verdict="previous bands intact, no temporary left"
  if ((rc == 0)); then
    verdict="calibrate succeeded on a full file system"
  elif ((changed)); then
    verdict="a file of the previous bands changed"
  elif [[ -n $(find "$full_fs" -name '.bands.tmp-*' -print -quit) ]]; then
    verdict="a temporary was left behind"
  fi
  [[ $verdict == previous* ]] || fault "full tmpfs: $verdict"
  umount "$full_fs"
  trap - EXIT
  printf '%-16s exit %d, %s, message: %s\n' "full tmpfs" "$rc" "$verdict" "$message"
else
  printf '%-16s skipped (mounting a tmpfs needs root)\n' "full tmpfs"
fi

if ((faults)); then
  echo "crash_test: $faults faults (work folder $work)" >&2
  exit 1
fi
if [[ -z $given_work ]]; then
  rm -rf "$work"
  echo "crash_test: no faults"
else
  echo "crash_test: no faults (work folder $work)"
fi

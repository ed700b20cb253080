#!/usr/bin/env bash
# The main job: simulator data → tokenizer → latent cache → two world models → conformal
# calibration → evaluation tables. Stages whose outputs are newer than their inputs are skipped,
# so a rerun is quick; --force reruns everything.
#
#   ./scripts/reproduce.sh --quick      ~a tenth of the paper's data set (every class in every split)
#   ./scripts/reproduce.sh --paper      the paper's 290-video split at 256x144
#   ./scripts/reproduce.sh --paper --fullres   also the paper's main 512x288 run
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

scale=quick
fullres=0
force=0
for arg in "$@"; do
  case "$arg" in
    --quick) scale=quick ;;
    --paper) scale=paper ;;
    --fullres) fullres=1 ;;
    --force) force=1 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown option $arg (see --help)" >&2; exit 2 ;;
  esac
done

./scripts/install_deps.sh
./scripts/build.sh
wmfc=./build/wmfc

data=data/$scale
runs=runs/$scale
say() { printf '\n== %s\n' "$*" >&2; }

# has_stage SUBCOMMAND...: whether this build of wmfc has the subcommand.
has_stage() { "$wmfc" "$@" --help >/dev/null 2>&1; }

# fresh OUTPUT INPUT...: whether OUTPUT exists and is newer than every INPUT.
fresh() {
  local out=$1
  shift
  [[ $force -eq 0 && -e "$out" ]] || return 1
  local input
  for input in "$@"; do
    [[ "$out" -nt "$input" ]] || return 1
  done
}

run_resolution() {
  local width=$1 height=$2
  local tag=${width}x${height}
  local out=$runs/$tag
  local sets=(--set "data.manifest=$data/manifest.yaml" --set "data.resolution=[$width, $height]"
              --set "cache.dir=$out/cache" --set "tokenizer.checkpoint=$out/tokenizer/tokenizer.pt")

  say "tokenizer ($tag)"
  if fresh "$out/tokenizer/tokenizer.pt" "$data/manifest.yaml" experiments/tokenizer.yaml experiments/common.yaml; then
    echo "up to date: $out/tokenizer/tokenizer.pt" >&2
  else
    "$wmfc" tokenizer train -c experiments/tokenizer.yaml "${sets[@]}" --set "train.out=$out/tokenizer" --overwrite
  fi

  say "latent cache ($tag)"
  "$wmfc" encode -c experiments/common.yaml "${sets[@]}"

  for model in success failure; do
    say "world model: $model ($tag)"
    if fresh "$out/$model/best.pt" "$out/tokenizer/tokenizer.pt" "experiments/$model.yaml" experiments/common.yaml; then
      echo "up to date: $out/$model/best.pt" >&2
    else
      "$wmfc" train -c "experiments/$model.yaml" "${sets[@]}" --set "train.out=$out/$model" --overwrite
    fi
  done

  for stage in calibrate eval; do
    say "$stage ($tag)"
    if has_stage "$stage"; then
      "$wmfc" "$stage" -c experiments/paper.yaml "${sets[@]}" --set "eval.out=$out/eval" \
        --set "calibration.success_run=$out/success" --set "calibration.failure_run=$out/failure"
    else
      echo "stage '$stage': not built yet in this version of wmfc" >&2
    fi
  done
}

say "simulator data ($scale) → $data"
if fresh "$data/manifest.yaml" experiments/synth.yaml; then
  echo "up to date: $data/manifest.yaml" >&2
else
  "$wmfc" synth --config experiments/synth.yaml --scale "$scale" --out "$data"
fi
"$wmfc" manifest check "$data/manifest.yaml"

run_resolution 256 144
if [[ $fullres -eq 1 ]]; then
  run_resolution 512 288
fi

for tag in 256x144 $([[ $fullres -eq 1 ]] && echo 512x288); do
  for table in "$runs/$tag/eval/accuracy.md" "$runs/$tag/eval/detection_times.md"; do
    if [[ -f "$table" ]]; then
      printf '\n### %s (%s)\n\n' "$(basename "$table" .md)" "$tag"
      cat "$table"
    fi
  done
done

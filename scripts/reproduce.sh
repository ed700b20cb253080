#!/usr/bin/env bash
# The main job: simulator data → tokenizer → latent cache → two world models → conformal
# calibration → evaluation tables. Stages whose outputs are newer than their inputs are skipped,
# so a rerun is quick; --force reruns everything.
#
#   ./scripts/reproduce.sh --quick      59 videos: every class in every split, calibration sets of 19
#   ./scripts/reproduce.sh --paper      the paper's split (257 videos) at 256x144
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

# Each stage's wall time, printed at the end ("where each minute goes").
stage="" stage_start=$SECONDS stage_times=()
end_stage() {
  [[ -n $stage ]] && stage_times+=("$(printf '%5d s  %s' $((SECONDS - stage_start)) "$stage")")
  stage_start=$SECONDS
}
say() {
  end_stage
  stage=$*
  printf '\n== %s\n' "$*" >&2
}

say "packages"
./scripts/install_deps.sh
say "build"
WMFC_TARGET=wmfc ./scripts/build.sh  # the binary only; test.sh builds the tests
wmfc=./build/wmfc                                     # also an input of the freshness checks
run=("$wmfc" ${WMFC_THREADS:+--threads "$WMFC_THREADS"})  # WMFC_THREADS: on a shared machine, 1

data=data/$scale
runs=runs/$scale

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
    "${run[@]}" tokenizer train -c experiments/tokenizer.yaml "${sets[@]}" --set "train.out=$out/tokenizer" --overwrite
  fi

  say "latent cache ($tag)"
  "${run[@]}" encode -c experiments/common.yaml "${sets[@]}"

  for model in success failure; do
    say "world model: $model ($tag)"
    if fresh "$out/$model/best.pt" "$out/tokenizer/tokenizer.pt" "experiments/$model.yaml" experiments/common.yaml; then
      echo "up to date: $out/$model/best.pt" >&2
    else
      "${run[@]}" train -c "experiments/$model.yaml" "${sets[@]}" --set "train.out=$out/$model" --overwrite
    fi
  done

  local eval_sets=("${sets[@]}" --set "calibration.success_run=$out/success"
                   --set "calibration.failure_run=$out/failure"
                   --set "calibration.bands=$out/bands.json" --set "eval.out=$out/eval")
  say "calibrate ($tag)"
  # Calibrate and eval also follow the binary: a new wmfc may score differently, and eval refuses
  # bands from another scoring config. They take minutes, training takes longer, so only they do.
  if fresh "$out/bands.json" "$out/success/best.pt" "$out/failure/best.pt" \
       experiments/paper.yaml "$wmfc"; then
    echo "up to date: $out/bands.json" >&2
  else
    "${run[@]}" calibrate -c experiments/paper.yaml "${eval_sets[@]}" >&2
  fi

  say "eval ($tag)"
  if fresh "$out/eval/per_video.csv" "$out/bands.json" experiments/paper.yaml "$wmfc"; then
    echo "up to date: $out/eval/per_video.csv" >&2
  else
    "${run[@]}" eval -c experiments/paper.yaml "${eval_sets[@]}" --quantile 0.9 0.95 1.0 >&2
  fi

  say "figures ($tag)"
  /usr/bin/python3 scripts/plot_distributions.py --per-video "$out/eval/per_video.csv" \
    --bands "$out/bands.json" --quantile 0.95 --out-dir "$out/eval" >&2
  /usr/bin/python3 scripts/plot_detection_bands.py --frame-scores "$out/eval/frame_scores.csv" \
    --per-video "$out/eval/per_video.csv" --bands "$out/bands.json" --quantile 0.95 >&2
}

say "simulator data ($scale) → $data"
if fresh "$data/manifest.yaml" experiments/synth.yaml; then
  echo "up to date: $data/manifest.yaml" >&2
else
  "${run[@]}" synth --config experiments/synth.yaml --scale "$scale" --out "$data"
fi
"${run[@]}" manifest check "$data/manifest.yaml"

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

if [[ $fullres -eq 1 ]]; then
  # The paper's main (512x288) and appendix (256x144) accuracy next to each other.
  printf '\n## Both resolutions\n\n'
  /usr/bin/python3 scripts/accuracy_side_by_side.py \
    "512x288=$runs/512x288/eval/accuracy.csv" "256x144=$runs/256x144/eval/accuracy.csv"
fi

# The verdict of each run (the end of its report.md) and the figures drawn from it.
for tag in 256x144 $([[ $fullres -eq 1 ]] && echo 512x288); do
  report=$runs/$tag/eval/report.md
  if [[ -f "$report" ]] && grep -q '^## Verdict' "$report"; then
    printf '\n# %s\n\n' "$tag"
    sed -n '/^## Verdict/,$p' "$report"
    printf '\nFigures: %s\n' "$(cd "$runs/$tag/eval" && ls -- *.png 2>/dev/null | tr '\n' ' ' || true)"
  fi
done

end_stage
printf '\n== wall time by stage (%d s in all)\n' "$SECONDS" >&2
printf '%s\n' "${stage_times[@]}" >&2

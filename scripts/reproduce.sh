#!/usr/bin/env bash
# The main job: simulator data → tokenizer → latent cache → two world models → conformal
# calibration → evaluation tables. Stages whose outputs are newer than their inputs are skipped,
# so a rerun is quick; --force reruns everything.
#
#   ./scripts/reproduce.sh --quick      81 videos: every class in every split, calibration sets of 30
#   ./scripts/reproduce.sh --paper      the paper's split (257 videos) at 256x144, the confirmation
#                                       set and the unseen site
#   ./scripts/reproduce.sh --paper --fullres   also the paper's main 512x288 run
#   ./scripts/reproduce.sh --quick --unseen --confirm    those two sets at quick scale too
#
# The data is one simulated site whose stations every split inspects (docs/simulator.md, "Sites").
# The bands and tables are those of the default detector (experiments/detector.yaml: every score
# under a functional, two-sided band, the verdict's detector the min-P combination of the
# gauge reader's confidence and the latent prediction error); the paper's configuration
# (experiments/paper.yaml: the latent prediction error, a constant band, the one-sided test) is
# calibrated and evaluated beside it, into runs/SCALE/RES/paper, and printed after its verdict.
# With --confirm (the default of --paper) the test videos of the confirmation set (the same site
# inspected again: `wmfc synth --video-seed 2`) are classified with the site's bands, into
# runs/SCALE/RES/confirm (its verdict.json beside the test split's); with --unseen (the default of
# --paper) those of the unseen-site set (`wmfc synth --regime new_scenes`: every video a new
# scene, none of the site's), into eval_unseen. Their accuracy tables follow the site's.
#
# With --confirm the verdicts also carry the ceiling (studies/ceiling.py, a measuring stick, never
# a detector): how well a classifier trained with all three classes' labels, OOD included,
# separates the classes from the latents and the per-pair scores of each video's last 2 s. The
# test split's is trained on every video of the confirmation set, the confirmation set's on every
# video of the main data set, into runs/SCALE/RES/ceiling. The scores of its videos stay in a
# score cache beside each latent cache (cache/scores, cache_confirm/scores: eval.score_cache), so
# that the two evals after it decide their test videos without scoring them again.
#
# It prints one line per stage, then the accuracy table at q = 0.90, the verdict, and where the
# report, the figures and the logs are. Every stage's whole output (tables, thresholds, the
# debug log) goes to runs/SCALE/logs/STAGE.log; a stage that fails prints the end of its log.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

scale=quick
fullres=0
force=0
unseen=0
confirm=0
for arg in "$@"; do
  case "$arg" in
    --quick) scale=quick ;;
    --paper) scale=paper ;;
    --fullres) fullres=1 ;;
    --unseen) unseen=1 ;;
    --force) force=1 ;;
    --confirm) confirm=1 ;;
    -h|--help) sed -n '2,34p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown option $arg (see --help)" >&2; exit 2 ;;
  esac
done
[[ $scale == paper ]] && unseen=1 && confirm=1

# Each stage's wall time, printed at the end ("where each minute goes").
stage="" stage_start=$SECONDS stage_times=()
end_stage() {
  [[ -n $stage ]] && stage_times+=("$(printf '%5d s  %s' $((SECONDS - stage_start)) "$stage")")
  stage_start=$SECONDS
}
say() {
  end_stage
  stage=$*
  printf '== %s\n' "$*" >&2
}

say "packages"
./scripts/install_deps.sh
say "build"
WMFC_TARGET=wmfc ./scripts/build.sh >&2  # the binary only (test.sh builds the tests); its output is a diagnostic
wmfc=./build/wmfc                                     # also an input of the freshness checks
# The default detector's configuration and the files it inherits (freshness inputs).
detector_yaml=(experiments/detector.yaml experiments/paper.yaml experiments/common.yaml)
data=data/$scale
unseen_data=data/${scale}_unseen
confirm_data=data/${scale}_confirm
runs=runs/$scale
logs=$runs/logs
mkdir -p "$logs"
# Progress bars on a terminal; elsewhere (CI, a pipe) nothing but warnings. The full log of
# every stage goes to its file either way.
if [[ -t 2 ]]; then console=(--log-level warn); else console=(--quiet); fi
# WMFC_THREADS: on a shared machine, 1.
threads=(${WMFC_THREADS:+--threads "$WMFC_THREADS"})

# wmfc_step NAME PATTERN ARGS...: runs `wmfc ARGS` with its results and its log in
# $logs/NAME.log and prints the lines of its results that match PATTERN (the stage's summary).
# On failure: the end of the log and its path, and the job stops with the command's exit code.
wmfc_step() {
  local name=$1 pattern=$2
  shift 2
  local log=$logs/$name.log results=$logs/$name.out
  rm -f "$log"
  local rc=0
  "$wmfc" "${threads[@]}" "${console[@]}" --log-file "$log" "$@" >"$results" || rc=$?
  cat "$results" >>"$log"
  rm -f "$results"
  if ((rc != 0)); then
    echo "reproduce.sh: wmfc $1 failed (exit $rc); the end of $log:" >&2
    tail -n 20 "$log" >&2
    exit "$rc"
  fi
  grep -E "$pattern" "$log" | grep -v '^\[' | sed 's/^/   /' >&2 || true
}

# up_to_date FILE: the message of a skipped stage.
up_to_date() { echo "   up to date: $1" >&2; }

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

# eval_other LABEL DATA NAME FOLDER [CEILING]: classifies the test videos of data set DATA with
# the bands of the run_resolution that calls it (its $out, $sets, $eval_sets, $tag), into
# $out/FOLDER, encoding them into $out/cache_NAME (eval encodes the test videos it lacks); its
# verdict carries the ceiling file CEILING when one is given, and then the scores come from the
# score cache the ceiling filled.
eval_other() {
  local label=$1 other=$2 name=$3 dir=$out/$4 ceiling_file=${5:-}
  local other_sets=(--set "data.manifest=$other/manifest.yaml"
                    --set "cache.dir=$out/cache_$name" --set "eval.out=$dir"
                    ${ceiling_file:+--set "eval.ceiling=$ceiling_file"
                                    --set "eval.score_cache=$out/cache_$name/scores"})
  say "eval on the $label ($tag)"
  if fresh "$dir/per_video.csv" "$out/bands.json" "$other/manifest.yaml" \
       "${detector_yaml[@]}" "$wmfc" ${ceiling_file:+"$ceiling_file"}; then
    up_to_date "$dir/per_video.csv"
  else
    wmfc_step "eval_${name}_$tag" '^wrote ' eval -c experiments/detector.yaml "${eval_sets[@]}" \
      "${other_sets[@]}" --quantile 0.9 0.95 1.0
  fi
}

# ceiling: the ceiling of the test split and of the confirmation set (the header), for the
# run_resolution that calls it. The per-pair scores of every video of both data sets come from
# `wmfc eval` with the site's bands on a manifest that puts them all in the test split
# (studies/wmfc_outputs.py as-test-manifest), the latents from the two latent caches. Those
# scores go to each latent cache's score cache, emptied first: a new wmfc may score differently.
ceiling() {
  local dir=$out/ceiling
  say "ceiling ($tag)"
  if fresh "$dir/test.json" "$out/bands.json" "$confirm_data/manifest.yaml" "${detector_yaml[@]}" \
       studies/ceiling.py "$wmfc" && [[ "$dir/confirm.json" -nt "$dir/test.json" ]]; then
    up_to_date "$dir/test.json"
    return
  fi
  mkdir -p "$dir"
  rm -rf "$out/cache/scores" "$out/cache_confirm/scores"
  local name set_data cache manifest hash
  declare -A folder
  for name in main confirm; do
    if [[ $name == main ]]; then set_data=$data cache=$out/cache; else set_data=$confirm_data cache=$out/cache_confirm; fi
    manifest=$(/usr/bin/python3 studies/wmfc_outputs.py as-test-manifest "$set_data")
    wmfc_step "ceiling_encode_${name}_$tag" '^encoded [1-9]' encode -c experiments/common.yaml \
      "${sets[@]}" --set "data.manifest=$manifest" --set "cache.dir=$cache"
    # The cache's folder for this tokenizer, as the encode log names it.
    hash=$(sed -n 's/.*latent cache .* (tokenizer [a-z]* \([0-9a-f]*\)).*/\1/p' \
      "$logs/ceiling_encode_${name}_$tag.log" | tail -n 1)
    [[ -n $hash && -d $cache/$hash ]] || {
      echo "reproduce.sh: cannot find the latent cache folder in $logs/ceiling_encode_${name}_$tag.log" >&2
      exit 1
    }
    folder[$name]="$set_data:$cache/$hash"
    wmfc_step "ceiling_scores_${name}_$tag" '^wrote ' eval -c experiments/detector.yaml \
      "${eval_sets[@]}" --set "data.manifest=$manifest" --set "cache.dir=$cache" \
      --set "eval.score_cache=$cache/scores" --set "eval.out=$dir/scores_$name" --quantile 0.9
  done
  local from to
  for to in main confirm; do
    [[ $to == main ]] && from=confirm || from=main
    /usr/bin/python3 studies/ceiling.py --train "${folder[$from]}" --test "${folder[$to]}" \
      --frame-scores "${folder[$from]%%:*}:$dir/scores_$from/frame_scores.csv" \
      --frame-scores "${folder[$to]%%:*}:$dir/scores_$to/frame_scores.csv" \
      --out "$dir/$([[ $to == main ]] && echo test || echo confirm).json" \
      >"$logs/ceiling_${to}_$tag.log" 2>&1 || {
      echo "reproduce.sh: studies/ceiling.py failed; the end of $logs/ceiling_${to}_$tag.log:" >&2
      tail -n 20 "$logs/ceiling_${to}_$tag.log" >&2
      exit 1
    }
    # The last table row is the chosen model's test accuracy.
    awk -F' *[|] *' -v set="$([[ $to == main ]] && echo "the test split" || echo "the confirmation set")" \
      '/^[|] (logistic|random)/ { o = $3; f = $4; s = $5; m = $6 }
       END { printf "   ceiling of %s: OOD %s / Fail %s / Succ %s %% (mean %s)\n", set, o, f, s, m }' \
      "$logs/ceiling_${to}_$tag.log" >&2
  done
}

# paper_configuration: the paper's configuration (experiments/paper.yaml: the latent prediction
# error alone, a constant band, the one-sided test), calibrated with the world models of the
# run_resolution that calls it and evaluated beside the default detector: its bands in
# $out/paper/bands.json, the test split's evaluation in $out/paper/eval and, with --confirm, the
# confirmation set's in $out/paper/confirm. Only the world models score, from the latent caches.
paper_configuration() {
  local dir=$out/paper
  local paper_sets=("${sets[@]}" --set "calibration.success_run=$out/success"
                    --set "calibration.failure_run=$out/failure"
                    --set "calibration.metrics=[latent_pred_error]"
                    --set "calibration.bands=$dir/bands.json")
  local paper_yaml=(experiments/paper.yaml experiments/common.yaml)
  say "the paper's configuration ($tag)"
  if fresh "$dir/bands.json" "$out/success/best.pt" "$out/failure/best.pt" "${paper_yaml[@]}" \
       "$wmfc"; then
    up_to_date "$dir/bands.json"
  else
    wmfc_step "calibrate_paper_$tag" '^wrote ' calibrate -c experiments/paper.yaml "${paper_sets[@]}"
  fi
  local target target_sets manifest
  for target in eval $([[ $confirm -eq 1 ]] && echo confirm); do
    target_sets=(--set "eval.out=$dir/$target")
    manifest=$data/manifest.yaml
    if [[ $target == confirm ]]; then
      manifest=$confirm_data/manifest.yaml
      target_sets+=(--set "data.manifest=$manifest" --set "cache.dir=$out/cache_confirm")
    fi
    if fresh "$dir/$target/per_video.csv" "$dir/bands.json" "$manifest" "${paper_yaml[@]}" \
         "$wmfc"; then
      up_to_date "$dir/$target/per_video.csv"
    else
      wmfc_step "eval_paper_${target}_$tag" '^wrote ' eval -c experiments/paper.yaml \
        "${paper_sets[@]}" "${target_sets[@]}" --quantile 0.9 0.95 1.0
    fi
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
    up_to_date "$out/tokenizer/tokenizer.pt"
  else
    wmfc_step "tokenizer_$tag" '^tokenizer .*PSNR' tokenizer train -c experiments/tokenizer.yaml \
      "${sets[@]}" --set "train.out=$out/tokenizer" --overwrite
  fi

  say "latent cache ($tag)"
  wmfc_step "encode_$tag" '^videos |^encoded [1-9]' encode -c experiments/common.yaml "${sets[@]}"

  for model in success failure; do
    say "world model: $model ($tag)"
    if fresh "$out/$model/best.pt" "$out/tokenizer/tokenizer.pt" "experiments/$model.yaml" experiments/common.yaml; then
      up_to_date "$out/$model/best.pt"
    else
      wmfc_step "train_${model}_$tag" '^trained ' train -c "experiments/$model.yaml" "${sets[@]}" \
        --set "train.out=$out/$model" --overwrite
    fi
  done

  local eval_sets=("${sets[@]}" --set "calibration.success_run=$out/success"
                   --set "calibration.failure_run=$out/failure"
                   --set "calibration.bands=$out/bands.json" --set "eval.out=$out/eval")
  say "calibrate ($tag)"
  # Calibrate and eval also follow the binary: a new wmfc may score differently, and eval refuses
  # bands from another scoring config. They take minutes, training takes longer, so only they do.
  if fresh "$out/bands.json" "$out/success/best.pt" "$out/failure/best.pt" \
       "${detector_yaml[@]}" "$wmfc"; then
    up_to_date "$out/bands.json"
  else
    wmfc_step "calibrate_$tag" '^wrote ' calibrate -c experiments/detector.yaml "${eval_sets[@]}"
  fi

  local test_ceiling=""
  if [[ $confirm -eq 1 ]]; then
    ceiling
    test_ceiling=$out/ceiling/test.json
  fi

  say "eval ($tag)"
  if fresh "$out/eval/per_video.csv" "$out/bands.json" "${detector_yaml[@]}" "$wmfc" \
       ${test_ceiling:+"$test_ceiling"}; then
    up_to_date "$out/eval/per_video.csv"
  else
    wmfc_step "eval_$tag" '^wrote ' eval -c experiments/detector.yaml "${eval_sets[@]}" \
      ${test_ceiling:+--set "eval.ceiling=$test_ceiling" --set "eval.score_cache=$out/cache/scores"} \
      --quantile 0.9 0.95 1.0
  fi

  # Other data sets' test videos, with the site's tokenizer and bands (caches of their own: the
  # data sets' videos share ids).
  [[ $confirm -eq 1 ]] && eval_other "confirmation set" "$confirm_data" confirm confirm \
    "$out/ceiling/confirm.json"
  [[ $unseen -eq 1 ]] && eval_other "unseen site" "$unseen_data" unseen eval_unseen
  paper_configuration

  say "figures ($tag)"
  {
    /usr/bin/python3 scripts/plot_distributions.py --per-video "$out/eval/per_video.csv" \
      --bands "$out/bands.json" --quantile 0.95 --out-dir "$out/eval"
    /usr/bin/python3 scripts/plot_detection_bands.py --frame-scores "$out/eval/frame_scores.csv" \
      --per-video "$out/eval/per_video.csv" --bands "$out/bands.json" --quantile 0.95
  } >"$logs/figures_$tag.log" 2>&1 || {
    echo "reproduce.sh: the figures failed; the end of $logs/figures_$tag.log:" >&2
    tail -n 20 "$logs/figures_$tag.log" >&2
    exit 1
  }
  echo "   $(cd "$out/eval" && ls -- *.png | wc -l) figures in $out/eval" >&2
}

say "simulator data ($scale) → $data"
if fresh "$data/manifest.yaml" experiments/synth.yaml; then
  up_to_date "$data/manifest.yaml"
else
  wmfc_step "synth" '^wrote |^the gauge reader|^\|' \
    synth --config experiments/synth.yaml --scale "$scale" --out "$data"
fi
wmfc_step "manifest" ': [0-9]+ videos|^(split|train|val|calib|test|all) |^site ' manifest check "$data/manifest.yaml"
if [[ $confirm -eq 1 ]]; then
  say "simulator data ($scale, confirmation set: the same site, video seed 2) → $confirm_data"
  if fresh "$confirm_data/manifest.yaml" experiments/synth.yaml; then
    up_to_date "$confirm_data/manifest.yaml"
  else
    wmfc_step "synth_confirm" '^wrote ' \
      synth --config experiments/synth.yaml --scale "$scale" --video-seed 2 --out "$confirm_data"
  fi
fi
if [[ $unseen -eq 1 ]]; then
  say "simulator data ($scale, unseen site) → $unseen_data"
  if fresh "$unseen_data/manifest.yaml" experiments/synth.yaml; then
    up_to_date "$unseen_data/manifest.yaml"
  else
    wmfc_step "synth_unseen" '^wrote |^regime ' \
      synth --config experiments/synth.yaml --scale "$scale" --regime new_scenes --splits test \
      --out "$unseen_data"
  fi
fi

run_resolution 256 144
if [[ $fullres -eq 1 ]]; then
  run_resolution 512 288
fi

end_stage
# The results: the accuracy at q = 0.90 and the detection times (every level and table are in
# the report), the verdict, and where everything is.
for tag in 256x144 $([[ $fullres -eq 1 ]] && echo 512x288); do
  eval_dir=$runs/$tag/eval
  printf '\n# Results (%s, %s)\n\n' "$scale" "$tag"
  printf '%s\n' "Accuracy: the share of each class's test videos given their class (Total), and of the" \
    "OOD videos on which the success (Succ) or failure (Fail) model's detector fired; (0,0):" \
    "videos inside both bands, read as failures (eval.undecided in experiments/detector.yaml;" \
    "the paper's configuration reads them by the larger p-value). Detection time: when a" \
    "detector fired, relative to the moment a human observer can tell (negative = earlier)." ""
  if [[ $scale == quick ]]; then
    printf '%s\n' "The quick scale checks the install and the pipeline end to end: with 4 or 5 test" \
      "videos per class its accuracies are no evidence either way (one video is 20 to 25" \
      "points). --paper runs the paper's split; its figures are in docs/results.md." ""
  fi
  # The q = 0.90 table of accuracy.md: from its heading to the next table's.
  awk '/^### Accuracy/ { on = /q = 0\.90$/ } on' "$eval_dir/accuracy.md"
  cat "$eval_dir/detection_times.md"
  printf '\n'
  sed -n '/^## Verdict/,$p' "$eval_dir/report.md"
  printf '\n'
  /usr/bin/python3 scripts/print_verdict.py "$eval_dir/verdict.json"
  printf '\nThe paper'"'"'s configuration (experiments/paper.yaml), on the same videos:\n'
  /usr/bin/python3 scripts/print_verdict.py "$runs/$tag/paper/eval/verdict.json"
  if [[ $confirm -eq 1 ]]; then
    printf '\n## The confirmation set (%s, %s): the same bands on %s\n\n' "$scale" "$tag" \
      "$confirm_data"
    awk '/^### Accuracy/ { on = /q = 0\.90$/ } on' "$runs/$tag/confirm/accuracy.md"
    printf '\n'
    /usr/bin/python3 scripts/print_verdict.py "$runs/$tag/confirm/verdict.json"
    printf '\nThe paper'"'"'s configuration, on the same videos:\n'
    /usr/bin/python3 scripts/print_verdict.py "$runs/$tag/paper/confirm/verdict.json"
  fi
  if [[ $unseen -eq 1 ]]; then
    printf '\n## The unseen site (%s, %s): the same bands on %s\n\n' "$scale" "$tag" "$unseen_data"
    awk '/^### Accuracy/ { on = /q = 0\.90$/ } on' "$runs/$tag/eval_unseen/accuracy.md"
    printf '\nIts report: %s/report.md\n' "$runs/$tag/eval_unseen"
  fi
  printf '\nFigures: %s/*.png; the whole output of every stage: %s/\n' "$eval_dir" "$logs"
  printf 'To look at in a browser (every test video against both bands, sortable, mistakes first): %s\n' \
    "$eval_dir/report.html"
done

if [[ $fullres -eq 1 ]]; then
  # The paper's main (512x288) and appendix (256x144) accuracy next to each other.
  printf '\n## Both resolutions\n\n'
  /usr/bin/python3 scripts/accuracy_side_by_side.py \
    "512x288=$runs/512x288/eval/accuracy.csv" "256x144=$runs/256x144/eval/accuracy.csv"
fi

printf '\n== wall time by stage (%d s in all)\n' "$SECONDS" >&2
printf '%s\n' "${stage_times[@]}" >&2

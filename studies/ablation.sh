#!/usr/bin/env bash
# Chooses world-model settings without the test split (studies/README.md, "Choosing the world
# model without the test split"). For each variant file it is given: trains the success and
# failure world models, reports the three predictors (floor, persistence, model) on the
# calibration pairs, fits the bands on the calibration split, and classifies the test videos of
# a *selection* data set: the same simulator with another seed (new scenes, photos, operators
# and conditions), never the test split of the data the tables are reported on. Prints
# studies/ablation_table.py's table.
#
#   studies/ablation.sh [options] experiments/ablation/VARIANT.yaml ...
#
# A variant is an experiment config (experiments/ablation/*.yaml: it inherits _base.yaml, the
# main job's paper.yaml on the paper-scale data, or another variant, with `base:`) that every
# wmfc command of the variant takes with -c: encode, train and predictors (each model with
# train.class and train.out set, as success.yaml and failure.yaml set them), calibrate and eval.
# Its results go to RUNS/<file name without .yaml>; a model whose predictors.json exists is not
# trained again, bands and tables that exist are kept.
#
# The data sets a variant names are made when missing: its data.manifest (the paper-scale data
# set DATA, or a pool: a folder pooled, pooled2, pooled3 or pooled4 holding DATA's videos and
# the train, val and calib videos of SELECT and of the first 0, 1, 3 or 7 further data sets
# EXTRA, EXTRA2, … as training videos; studies/pool_training_videos.py), its tokenizer
# (trained on DATA with experiments/tokenizer.yaml) and the selection set. The selection set's
# test videos are encoded into a cache of their own, <cache.dir>_select (the cache names entries
# by video id, and every data set has a v000).
#
# Options (defaults in brackets):
#   --runs DIR                 where the variants' runs go [runs/ablation]
#   --test TEST                a conformal test, one_sided or two_sided; repeatable [both]
#   --set KEY=VALUE            one more override for every wmfc command (repeatable), e.g. a
#                              short smoke run: --set train.epochs=2
#   --data DIR                 the paper-scale data set [data/paper]
#   --select DIR, --select-seed N   the selection set [data/select, 7]
#   --extra DIR, --extra-seed N     the pools' further data sets: DIR, DIR2, DIR3, … made with
#                              seeds N, N+1, … [data/extra, 9]
#   --confirm-seed N           the seed WMFC_CONFIRM's set is made with when missing [8]
# Environment (the machine): WMFC_BINARY (a wmfc built elsewhere, e.g. a copy kept while build/
# is rebuilt; default: build/wmfc, built here), WMFC_THREADS (wmfc --threads; 1 on a machine
# shared with other jobs), WMFC_CONFIRM (a confirmation set, e.g. data/confirm: its test videos
# are also classified with each test's bands, into RUNS/<variant>/<test>/confirm, a second unseen
# set that checks what the selection set chose; cache <cache.dir>_confirm).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
caller=$PWD

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
runs=runs/ablation data=data/paper select=data/select select_seed=7 extra=data/extra
extra_seed=9 confirm_seed=8
tests=() user_sets=() variants=()
while (($#)); do
  case $1 in
    -h | --help) usage; exit 0 ;;
    --runs | --test | --set | --data | --select | --select-seed | --extra | --extra-seed | --confirm-seed)
      [[ $# -ge 2 ]] || { echo "ablation.sh: $1 needs a value" >&2; exit 2; }
      case $1 in
        --runs) runs=$2 ;;
        --test) tests+=("$2") ;;
        --set) user_sets+=(--set "$2") ;;
        --data) data=$2 ;;
        --select) select=$2 ;;
        --select-seed) select_seed=$2 ;;
        --extra) extra=$2 ;;
        --extra-seed) extra_seed=$2 ;;
        --confirm-seed) confirm_seed=$2 ;;
      esac
      shift 2 ;;
    -*) echo "ablation.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) variants+=("$1"); shift ;;
  esac
done
((${#tests[@]})) || tests=(one_sided two_sided)
# Paths on the command line are the caller's; the commands run in the repository.
here() { [[ $1 == /* || $caller == "$root" ]] && printf '%s' "$1" || printf '%s' "$caller/$1"; }
runs=$(here "$runs") data=$(here "$data") select=$(here "$select") extra=$(here "$extra")
for i in "${!variants[@]}"; do variants[$i]=$(here "${variants[$i]}"); done
confirm=${WMFC_CONFIRM:+$(here "$WMFC_CONFIRM")}
cd "$root"
if ((${#variants[@]} == 0)); then
  echo "ablation.sh: no variant files (e.g. experiments/ablation/unet_res_k2.yaml; see --help)" >&2
  exit 2
fi
declare -A seen=()
names=()
for variant in "${variants[@]}"; do
  [[ -f $variant && $variant == *.yaml ]] ||
    { echo "ablation.sh: $variant: not a variant file (*.yaml)" >&2; exit 2; }
  name=$(basename "$variant" .yaml)
  [[ -z ${seen[$name]+x} ]] ||
    { echo "ablation.sh: two variant files named $name.yaml (one run folder each)" >&2; exit 2; }
  seen[$name]=1
  names+=("$name")
done
wmfc=("${WMFC_BINARY:-./build/wmfc}" ${WMFC_THREADS:+--threads "$WMFC_THREADS"})
outputs=(/usr/bin/python3 studies/wmfc_outputs.py)

say() { printf '\n== %s\n' "$*" >&2; }
# config VARIANT KEY: the variant's value of KEY as its commands run with it, the command line's
# --set applied (`wmfc config show`: base: merged, defaults filled in, a path resolved against
# the file that set it and relative to the repository when inside it; a list in YAML flow style,
# as --set takes it).
config() { "${wmfc[@]}" config show -c "$1" "${user_sets[@]}" --key "$2"; }
# synth_once DIR SEED: a paper-scale simulator data set in DIR, made when missing.
synth_once() {
  [[ -f $1/manifest.yaml ]] ||
    "${wmfc[@]}" synth --config experiments/synth.yaml --scale paper --seed "$2" --out "$1"
}
# make_pool OUT N: OUT/manifest.yaml with the training videos of DATA, SELECT and the first N
# further data sets (EXTRA, EXTRA2, …: seeds EXTRA_SEED, EXTRA_SEED + 1, …).
make_pool() {
  local out=$1 n=$2 more=() dir i
  for ((i = 0; i < n; i++)); do
    dir=$extra$( ((i == 0)) || echo $((i + 1)))
    synth_once "$dir" $((extra_seed + i))
    more+=("$dir")
  done
  /usr/bin/python3 studies/pool_training_videos.py "$data" "$select" "${more[@]}" "$out"
}
# The data set of a variant's data.manifest, made when missing.
make_training_data() {
  local manifest=$1 dir
  dir=$(dirname "$manifest")
  [[ -f $manifest ]] && return
  case $(basename "$dir") in
    pooled) make_pool "$dir" 0 ;;
    pooled2) make_pool "$dir" 1 ;;
    pooled3) make_pool "$dir" 3 ;;
    pooled4) make_pool "$dir" 7 ;;
    *)
      echo "ablation.sh: $manifest: no such data set (only DATA and the pools are made here)" >&2
      exit 2 ;;
  esac
}

[[ -n ${WMFC_BINARY:-} ]] || ./scripts/build.sh
[[ -f $data/manifest.yaml ]] ||
  "${wmfc[@]}" synth --config experiments/synth.yaml --scale paper --out "$data"
synth_once "$select" "$select_seed"
# Only the selection (and confirmation) set's test videos are classified: the loop encodes just
# those.
"${outputs[@]}" split-manifest "$select" test >/dev/null
if [[ -n $confirm ]]; then
  synth_once "$confirm" "$confirm_seed"
  "${outputs[@]}" split-manifest "$confirm" test >/dev/null
fi

for i in "${!variants[@]}"; do
  variant=${variants[$i]} name=${names[$i]}
  out=$runs/$name
  manifest=$(config "$variant" data.manifest)
  tokenizer=$(config "$variant" tokenizer.checkpoint)
  cache=$(config "$variant" cache.dir)
  make_training_data "$manifest"
  if [[ ! -f $tokenizer ]]; then
    resolution=$(config "$variant" data.resolution)
    "${wmfc[@]}" tokenizer train -c experiments/tokenizer.yaml \
      --set "data.manifest=$data/manifest.yaml" --set "data.resolution=$resolution" \
      --set "cache.dir=$cache" --set "tokenizer.checkpoint=$tokenizer" \
      --set "train.out=$(dirname "$tokenizer")"
  fi
  sets=(-c "$variant" "${user_sets[@]}")
  select_sets=(--set "data.manifest=$select/manifest_test.yaml" --set "cache.dir=${cache}_select")
  confirm_sets=(--set "data.manifest=$confirm/manifest_test.yaml" --set "cache.dir=${cache}_confirm")
  mkdir -p "$out"
  # The variant's frames (its manifest, data.skip, data.trim_frames) for training and for the
  # selection set: encoded by the first variant that needs them, cache hits after.
  "${wmfc[@]}" encode "${sets[@]}"
  "${wmfc[@]}" encode "${sets[@]}" "${select_sets[@]}"
  [[ -z $confirm ]] || "${wmfc[@]}" encode "${sets[@]}" "${confirm_sets[@]}"
  printf '%s\n' "$variant" >"$out/variant.txt"
  for model in success failure; do
    say "$name: world model $model"
    model_sets=(--set "train.class=$model" --set "train.out=$out/$model")
    if [[ ! -f $out/$model/predictors.json ]]; then
      start=$(date +%s)
      "${wmfc[@]}" train "${sets[@]}" "${model_sets[@]}" --overwrite
      echo "$(($(date +%s) - start))" >"$out/$model/train_seconds.txt"
    fi
    "${wmfc[@]}" predictors "${sets[@]}" "${model_sets[@]}" --split calib --latent-only >/dev/null
  done
  for test in "${tests[@]}"; do
    say "$name: calibrate and classify the selection set ($test)"
    eval_sets=("${sets[@]}" --set "calibration.success_run=$out/success"
               --set "calibration.failure_run=$out/failure" --set "calibration.test=$test"
               --set "calibration.bands=$out/$test/bands.json")
    [[ -f $out/$test/bands.json ]] || "${wmfc[@]}" calibrate "${eval_sets[@]}" >&2
    [[ -f $out/$test/select/accuracy.csv ]] ||
      "${wmfc[@]}" eval "${eval_sets[@]}" "${select_sets[@]}" \
        --set "eval.out=$out/$test/select" --quantile 0.9 0.95 1.0 >/dev/null
    [[ -z $confirm || -f $out/$test/confirm/accuracy.csv ]] ||
      "${wmfc[@]}" eval "${eval_sets[@]}" "${confirm_sets[@]}" \
        --set "eval.out=$out/$test/confirm" --quantile 0.9 0.95 1.0 >/dev/null
  done
done

/usr/bin/python3 studies/ablation_table.py "$runs" "${names[@]}"

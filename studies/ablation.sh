#!/usr/bin/env bash
# Chooses the world model's defaults without the test split (docs/results.md, "Choosing the
# world model without the test split"). For each variant: trains the success and failure world
# models on the paper-scale data, reports the three predictors (floor, persistence, model) on the
# calibration pairs, fits the bands on the calibration split, and classifies the test videos of
# a *selection* data set: the same simulator with another seed (new scenes, photos, operators and
# conditions), never the test split of the data the tables are reported on.
#
#   ./scripts/ablation.sh                 the variants of docs/results.md (`order` below)
#   ./scripts/ablation.sh flat_res_k1 …   only these
#
# Variants with the word `_pool` in their name (unet_res_k2_pool, unet_res_k2_pool_lr3e-4, …)
# train on more videos: the train, val and calib videos of the selection set join the train
# split (scripts/pool_training_videos.py writes that manifest into WMFC_POOLED, data/pooled);
# validation, calibration and the classified videos stay the same.
#
# Variants with the word `_pool2` add the train, val and calib videos of a third data set (seed
# 9, WMFC_EXTRA, data/extra; pooled into WMFC_POOLED2, data/pooled2). Those with `_pool3` add
# those of two more (seeds 10 and 11, data/extra2 and data/extra3; pooled into WMFC_POOLED3,
# data/pooled3), `_pool4` those of four more again (seeds 12 to 15, data/extra4 to
# data/extra7; WMFC_POOLED4, data/pooled4).
#
# WMFC_CONFIRM=data/confirm also classifies the test videos of a *confirmation* set
# (WMFC_CONFIRM_SEED, 8; made when missing) with each test's bands, into
# <variant>/<test>/confirm: a second unseen set that checks what the selection set chose.
#
# Paths (environment): WMFC_DATA (data/paper), WMFC_SELECT (data/select), WMFC_RUNS
# (runs/ablation), WMFC_ABLATION_SET (more overrides for every variant, e.g. a short smoke run:
# "--set train.epochs=2"), WMFC_ABLATION_TESTS (the conformal tests to run, default
# "one_sided two_sided"), WMFC_THREADS (wmfc --threads; 1 on a machine shared with other jobs),
# WMFC_BINARY (a wmfc built elsewhere, e.g. a copy kept while build/ is rebuilt; default: build/wmfc,
# built here);
# the tokenizer and latent cache are those of `reproduce.sh --paper`
# (runs/paper/256x144), made here when missing. The table: scripts/ablation_table.py.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

data=${WMFC_DATA:-data/paper}
select=${WMFC_SELECT:-data/select}
pooled=${WMFC_POOLED:-data/pooled}
pooled2=${WMFC_POOLED2:-data/pooled2}
extra=${WMFC_EXTRA:-data/extra}
extra_seed=${WMFC_EXTRA_SEED:-9}
pooled3=${WMFC_POOLED3:-data/pooled3}
pooled4=${WMFC_POOLED4:-data/pooled4}
runs=${WMFC_RUNS:-runs/ablation}
base=${WMFC_BASE:-runs/paper/256x144}
select_seed=${WMFC_SELECT_SEED:-7}
confirm=${WMFC_CONFIRM:-}
confirm_seed=${WMFC_CONFIRM_SEED:-8}
wmfc=("${WMFC_BINARY:-./build/wmfc}" ${WMFC_THREADS:+--threads "$WMFC_THREADS"})

# name: the config overrides that differ from experiments/common.yaml
flat="--set world_model.bottleneck_width=0 --set world_model.width=48"
unet="--set world_model.bottleneck_width=128 --set world_model.width=64"
direct="--set world_model.residual=false"
residual="--set world_model.residual=true"
latent="--set train.objective=latent --set train.epochs=60"  # early stopping ends it before
declare -A variants=(
  [flat_res_k1]="$flat $residual --set world_model.history=1"
  [flat_res_k2]="$flat $residual --set world_model.history=2 $latent"
  [unet_dir_k1]="$unet $direct --set world_model.history=1 $latent"
  [unet_dir_k2]="$unet $direct --set world_model.history=2 $latent"
  [unet_res_k2]="$unet $residual --set world_model.history=2 $latent"
)
# More training videos (about 5.6 times the pairs): a stated budget of 20 epochs.
pool="--set data.manifest=$pooled/manifest.yaml --set train.epochs=20"
variants[unet_dir_k2_pool]="${variants[unet_dir_k2]} $pool"
variants[unet_res_k2_pool]="${variants[unet_res_k2]} $pool"
# At lr 3e-4: the pooled failure model at 1e-3 collapsed to persistence in its second epoch
# (docs/results.md).
variants[unet_res_k2_pool_lr3e-4]="${variants[unet_res_k2_pool]} --set train.lr=0.0003"
# Outlier exposure (train.contrast): each model also sees the other class's train pairs after
# their onset and is pushed to predict them no better than twice persistence.
variants[unet_res_k2_pool_lr3e-4_contrast]="${variants[unet_res_k2_pool_lr3e-4]} --set train.contrast.weight=1"
# Twice those videos again (a third data set, seed 9: WMFC_EXTRA) at the same number of steps
# (10 epochs), with the other class as outliers.
pool2="--set data.manifest=$pooled2/manifest.yaml --set train.epochs=10"
variants[unet_res_k2_pool2_lr3e-4_contrast]="${variants[unet_res_k2]} $pool2 --set train.lr=0.0003 --set train.contrast.weight=1"
# Twice those videos again (seeds 10 and 11), at the same number of steps (5 epochs), and twice
# again (seeds 12 to 15) at 5 epochs (the steps of the 10-epoch `_pool3` row, the best of
# docs/results.md).
pool3="--set data.manifest=$pooled3/manifest.yaml --set train.epochs=5"
variants[unet_res_k2_pool3_lr3e-4_contrast]="${variants[unet_res_k2]} $pool3 --set train.lr=0.0003 --set train.contrast.weight=1"
# The same at two and four times the steps (10 and 20 epochs).
variants[unet_res_k2_pool3_lr3e-4_contrast_e10]="${variants[unet_res_k2_pool3_lr3e-4_contrast]} --set train.epochs=10"
variants[unet_res_k2_pool3_lr3e-4_contrast_e20]="${variants[unet_res_k2_pool3_lr3e-4_contrast]} --set train.epochs=20"
pool4="--set data.manifest=$pooled4/manifest.yaml --set train.epochs=5"
variants[unet_res_k2_pool4_lr3e-4_contrast]="${variants[unet_res_k2]} $pool4 --set train.lr=0.0003 --set train.contrast.weight=1"
# Pairs 0.5 s apart (every 5th frame: 20 kept frames of the 10 s videos), so that a pair carries
# where the camera goes, on the pooled videos, at lr 3e-4 and at most 60 epochs.
skip5="--set data.skip=5 --set data.trim_frames=20 --set train.epochs=60 --set train.lr=0.0003"
variants[unet_res_k2_skip5_pool]="${variants[unet_res_k2]} --set data.manifest=$pooled/manifest.yaml $skip5"
# Pairs a second apart (every 10th frame: 10 kept frames), the horizon at which a success
# converges on the gauge and a failure does not.
skip10="--set data.skip=10 --set data.trim_frames=10 --set train.epochs=60 --set train.lr=0.0003"
variants[unet_res_k2_skip10_pool]="${variants[unet_res_k2]} --set data.manifest=$pooled/manifest.yaml $skip10"
order=(flat_res_k1 unet_dir_k2 unet_res_k2)  # the table of docs/results.md; the others by name
[[ $# -gt 0 ]] && order=("$@")

say() { printf '\n== %s\n' "$*" >&2; }
sets=(--set "data.manifest=$data/manifest.yaml" --set "data.resolution=[256, 144]"
      --set "cache.dir=$base/cache" --set "tokenizer.checkpoint=$base/tokenizer/tokenizer.pt")

[[ -n ${WMFC_BINARY:-} ]] || ./scripts/build.sh
[[ -f $data/manifest.yaml ]] ||
  "${wmfc[@]}" synth --config experiments/synth.yaml --scale paper --out "$data"
[[ -f $select/manifest.yaml ]] ||
  "${wmfc[@]}" synth --config experiments/synth.yaml --scale paper --seed "$select_seed" --out "$select"
[[ -f $base/tokenizer/tokenizer.pt ]] ||
  "${wmfc[@]}" tokenizer train -c experiments/tokenizer.yaml "${sets[@]}" --set "train.out=$base/tokenizer"
# make_pool OUT N: a manifest OUT/manifest.yaml with the training videos of DATA, SELECT and the
# first N further data sets (data/extra, data/extra2, …: seeds 9, 10, …), made when missing.
make_pool() {
  local out=$1 n=$2 more=() dir i
  [[ -f $out/manifest.yaml ]] && return
  for ((i = 0; i < n; i++)); do
    dir=$extra$( ((i == 0)) || echo $((i + 1)))
    [[ -f $dir/manifest.yaml ]] ||
      "${wmfc[@]}" synth --config experiments/synth.yaml --scale paper --seed $((extra_seed + i)) \
        --out "$dir"
    more+=("$dir")
  done
  /usr/bin/python3 scripts/pool_training_videos.py "$data" "$select" "${more[@]}" "$out"
}
# wants SUFFIX: whether a variant asked for has SUFFIX as a word of its name (`_pool` is a word
# of unet_res_k2_pool and unet_res_k2_pool_lr3e-4, not of unet_res_k2_pool2_lr3e-4_contrast).
wants() {
  local name
  for name in "${order[@]}"; do [[ $name == *"$1" || $name == *"$1"_* ]] && return 0; done
  return 1
}
if wants _pool; then make_pool "$pooled" 0; fi
if wants _pool2; then make_pool "$pooled2" 1; fi
if wants _pool3; then make_pool "$pooled3" 3; fi
if wants _pool4; then make_pool "$pooled4" 7; fi
# Only the selection (and confirmation) set's test videos are classified: the loop encodes just
# those, into a latent cache of their own (the cache names entries by video id, and every data set
# has a v000).
test_videos() {
  { sed -n '1,/^videos:/p' "$1/manifest.yaml"; grep 'split: test' "$1/manifest.yaml"; } \
    >"$1/manifest_test.yaml"
}
test_videos "$select"
select_sets=(--set "data.manifest=$select/manifest_test.yaml" --set "cache.dir=$base/cache_select")
if [[ -n $confirm ]]; then
  [[ -f $confirm/manifest.yaml ]] ||
    "${wmfc[@]}" synth --config experiments/synth.yaml --scale paper --seed "$confirm_seed" \
      --out "$confirm"
  test_videos "$confirm"
  confirm_sets=(--set "data.manifest=$confirm/manifest_test.yaml" --set "cache.dir=$base/cache_confirm")
fi

for name in "${order[@]}"; do
  [[ -n ${variants[$name]+x} ]] || { echo "ablation.sh: unknown variant $name" >&2; exit 2; }
  read -r -a overrides <<<"${variants[$name]} ${WMFC_ABLATION_SET:-}"
  out=$runs/$name
  mkdir -p "$out"
  # The variant's frames (its manifest, data.skip, data.trim_frames) for training and for the
  # selection set: encoded by the first variant that needs them, cache hits after.
  "${wmfc[@]}" encode -c experiments/common.yaml "${sets[@]}" "${overrides[@]}"
  "${wmfc[@]}" encode -c experiments/common.yaml "${sets[@]}" "${overrides[@]}" "${select_sets[@]}"
  [[ -z $confirm ]] ||
    "${wmfc[@]}" encode -c experiments/common.yaml "${sets[@]}" "${overrides[@]}" "${confirm_sets[@]}"
  printf '%s\n' "${variants[$name]}" >"$out/variant.txt"
  for model in success failure; do
    say "$name: world model $model"
    if [[ ! -f $out/$model/predictors.json ]]; then
      start=$(date +%s)
      "${wmfc[@]}" train -c "experiments/$model.yaml" "${sets[@]}" "${overrides[@]}" \
        --set "train.out=$out/$model" --overwrite
      echo "$(( $(date +%s) - start ))" >"$out/$model/train_seconds.txt"
    fi
    "${wmfc[@]}" predictors -c "experiments/$model.yaml" "${sets[@]}" "${overrides[@]}" \
      --set "train.out=$out/$model" --split calib --latent-only >/dev/null
  done
  for test in ${WMFC_ABLATION_TESTS:-one_sided two_sided}; do
    say "$name: calibrate and classify the selection set ($test)"
    eval_sets=("${sets[@]}" "${overrides[@]}" --set "calibration.success_run=$out/success"
               --set "calibration.failure_run=$out/failure" --set "calibration.test=$test"
               --set "calibration.bands=$out/$test/bands.json")
    [[ -f $out/$test/bands.json ]] ||
      "${wmfc[@]}" calibrate -c experiments/paper.yaml "${eval_sets[@]}" >&2
    [[ -f $out/$test/select/accuracy.csv ]] ||
      "${wmfc[@]}" eval -c experiments/paper.yaml "${eval_sets[@]}" "${select_sets[@]}" \
        --set "eval.out=$out/$test/select" --quantile 0.9 0.95 1.0 >/dev/null
    [[ -z $confirm || -f $out/$test/confirm/accuracy.csv ]] ||
      "${wmfc[@]}" eval -c experiments/paper.yaml "${eval_sets[@]}" "${confirm_sets[@]}" \
        --set "eval.out=$out/$test/confirm" --quantile 0.9 0.95 1.0 >/dev/null
  done
done

/usr/bin/python3 scripts/ablation_table.py "$runs" "${order[@]}"

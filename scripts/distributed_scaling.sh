#!/usr/bin/env bash
# Data-parallel scaling on this machine (docs/distributed.md): the success world model trained
# for EPOCHS epochs as 1 process × T threads with batch 2B, then as 2 ranks × T/2 threads with
# batch B each (the same global batch), on the data and tokenizer of `./scripts/reproduce.sh
# --quick`. Prints pairs/s of the last epoch for each and their ratio.
#   scripts/distributed_scaling.sh [EPOCHS=3] [B=16]
# Environment: WMFC_BINARY (default build/wmfc), WMFC_THREADS (T, default nproc).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
epochs=${1:-3}
batch=${2:-16}
wmfc=${WMFC_BINARY:-build/wmfc}
threads=${WMFC_THREADS:-$(nproc)}
half=$((threads / 2 > 0 ? threads / 2 : 1))
runs=runs/quick/256x144
if [[ ! -f $runs/tokenizer/tokenizer.pt ]]; then
  echo "distributed_scaling: no $runs/tokenizer/tokenizer.pt; run ./scripts/reproduce.sh --quick first" >&2
  exit 2
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sets=(--set "data.manifest=data/quick/manifest.yaml" --set "cache.dir=$runs/cache"
      --set "tokenizer.checkpoint=$runs/tokenizer/tokenizer.pt" --set "train.epochs=$epochs"
      --set "train.early_stopping.patience=$((epochs + 1))")
# pairs/s of the last epoch in a run folder's metrics.csv.
rate() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "pairs_per_s") c = i; next } { v = $c } END { printf "%.1f", v }' "$1/metrics.csv"
}
"$wmfc" --quiet --threads "$threads" train -c experiments/success.yaml "${sets[@]}" \
  --set "train.batch_size=$((2 * batch))" --set "train.out=$work/one" >/dev/null
"$wmfc" --quiet launch --nproc 2 -- --quiet --threads "$half" train -c experiments/success.yaml \
  "${sets[@]}" --set "train.batch_size=$batch" --set "train.out=$work/two" >/dev/null
one=$(rate "$work/one")
two=$(rate "$work/two")
echo "| run | threads per process | batch per process | pairs/s (epoch $epochs) |"
echo "|---|---:|---:|---:|"
echo "| 1 process | $threads | $((2 * batch)) | $one |"
echo "| 2 ranks (Gloo, loopback) | $half | $batch | $two |"
awk -v a="$two" -v b="$one" 'BEGIN { printf "2 ranks / 1 process: %.2f\n", a / b }'

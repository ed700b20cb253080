#!/usr/bin/env bash
# Chooses the detector's band and test without the test split or a left-out OOD condition
# (studies/README.md, "Choosing the detector"). With the tokenizer and world models of one run
# of ./scripts/reproduce.sh, for each configuration below: fits the bands on the main data set's
# calibration split, then classifies the test videos of the selection set, of the main data set
# and of the confirmation set (the same site, other video seeds: `wmfc synth --video-seed`), into
# OUT/<configuration>/{select,test,confirm}. Ends with studies/select_detector.py's choice.
#
#   studies/detector_choice.sh RUN DATA SELECT CONFIRM OUT
#
#   RUN       a run folder of reproduce.sh, e.g. runs/paper/256x144 (tokenizer/, success/, failure/)
#   DATA      its data set, e.g. data/paper
#   SELECT    the selection set, CONFIRM the confirmation set (made when missing, video seeds 1, 2)
#   OUT       where the configurations' bands and evaluations go, e.g. runs/paper/detector_choice
#
# Configurations: calibration.band of BANDS (default: constant functional) × calibration.test of
# TESTS (default: one_sided two_sided) × calibration.band_window of WINDOWS (folder suffix
# _w<pairs> where above 1) × calibration.reader_resolution of READER_RESOLUTIONS (default: model;
# folder suffix _source for source) × calibration.band_statistic of STATISTICS (default:
# extremes; folder suffix _last for last) × calibration.frame_stats_tail of TAILS (default: 0;
# folder suffix _tail<frames> where above 0) × calibration.reader_rim of RIMS (default: false;
# folder suffix _rim for true) × eval.undecided of UNDECIDED (default: pvalue; folder suffix
# _undecided_<class> for a class) × calibration.band_reference of REFERENCES (default:
# trajectory; folder suffix _pair for pair), each with the metrics of METRICS (default: every metric that scores latents, and
# the frame-statistics baseline; reconstruction_error and training_loss decode every prediction,
# which takes most of the time), and the combinations of COMBINATIONS (eval.combinations; default:
# the frame statistics with each other metric, under Bonferroni and under the Cauchy rule: the
# frame statistics see what the world models miss, and the other way round). A bands file or
# evaluation that exists is kept.
# Environment: WMFC_BINARY (default build/wmfc), WMFC_THREADS (wmfc --threads), METRICS (a YAML
# list of metric keys), WINDOWS (band windows in pairs, separated by spaces; default 1),
# READER_RESOLUTIONS, STATISTICS, TAILS, RIMS, UNDECIDED and REFERENCES (words separated by spaces, as above), COMBINATIONS (a YAML list of combination keys, [] for none), CONFIG (the
# experiment config RUN's world models were trained with, default experiments/paper.yaml; e.g.
# experiments/ablation/flat_res_k1_head.yaml for models with a class head), SETS (more --set
# overrides for every calibrate and eval, KEY=VALUE words separated by spaces, e.g.
# SETS="calibration.stats_split=calib").
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [[ $# -ne 5 || $1 == -h || $1 == --help ]]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'
  [[ $# -eq 5 ]] && exit 0 || exit 2
fi
run=$1 data=$2 select=$3 confirm=$4 out=$5
wmfc=${WMFC_BINARY:-$root/build/wmfc}
threads=(${WMFC_THREADS:+--threads "$WMFC_THREADS"})
config=${CONFIG:-$root/experiments/paper.yaml}

metrics=${METRICS:-[latent_pred_error, latent_pred_ratio, latent_std, mahalanobis, pca_residual, l2_to_mean, cosine_to_mean, knn_distance, frame_stats]}
if [[ -z ${COMBINATIONS:-} ]]; then
  combos=()
  for metric in $(tr -d '[],' <<<"$metrics"); do
    [[ $metric == frame_stats ]] && continue
    for rule in bonferroni cauchy; do combos+=("\"$rule(frame_stats+$metric)\""); done
  done
  COMBINATIONS="[$(IFS=,; echo "${combos[*]}")]"
fi
base=(--set "calibration.metrics=$metrics" --set "data.manifest=$data/manifest.yaml" --set "data.resolution=[256, 144]"
      --set "cache.dir=$run/cache" --set "tokenizer.checkpoint=$run/tokenizer/tokenizer.pt"
      --set "calibration.success_run=$run/success" --set "calibration.failure_run=$run/failure")
read -ra extra_sets <<<"${SETS:-}"
for kv in ${extra_sets[@]+"${extra_sets[@]}"}; do base+=(--set "$kv"); done

seed=1
for set_dir in "$select" "$confirm"; do
  if [[ ! -e $set_dir/manifest.yaml ]]; then
    echo "== $set_dir: the same site, video seed $seed" >&2
    "$wmfc" "${threads[@]}" --quiet synth --config "$root/experiments/synth.yaml" --scale paper \
      --video-seed "$seed" --out "$set_dir"
  fi
  seed=$((seed + 1))
done

for reference in ${REFERENCES:-trajectory}; do
for undecided in ${UNDECIDED:-pvalue}; do
for rim in ${RIMS:-false}; do
for tail in ${TAILS:-0}; do
for statistic in ${STATISTICS:-extremes}; do
for reader in ${READER_RESOLUTIONS:-model}; do
 for window in ${WINDOWS:-1}; do
  for band in ${BANDS:-constant functional}; do
    for test in ${TESTS:-one_sided two_sided}; do
      name=${band}_${test}
      [[ $window == 1 ]] || name+=_w$window
      [[ $reader == model ]] || name+=_$reader
      [[ $statistic == extremes ]] || name+=_$statistic
      [[ $tail == 0 ]] || name+=_tail$tail
      [[ $rim == false ]] || name+=_rim
      [[ $undecided == pvalue ]] || name+=_undecided_$undecided
      [[ $reference == trajectory ]] || name+=_$reference
      dir=$out/$name
      mkdir -p "$dir"
      sets=("${base[@]}" --set "calibration.band=$band" --set "calibration.test=$test"
            --set "calibration.band_window=$window" --set "calibration.reader_resolution=$reader"
            --set "calibration.band_statistic=$statistic"
            --set "calibration.frame_stats_tail=$tail" --set "calibration.reader_rim=$rim"
            --set "eval.undecided=$undecided" --set "calibration.band_reference=$reference"
            --set "calibration.bands=$dir/bands.json")
      if [[ ! -e $dir/bands.json ]]; then
        echo "== $name: calibrate" >&2
        "$wmfc" "${threads[@]}" --quiet calibrate -c "$config" "${sets[@]}" >"$dir/calibrate.md"
      fi
      for target in select test confirm; do
        case $target in
          test) target_sets=() ;;
          select) target_sets=(--set "data.manifest=$select/manifest.yaml"
                               --set "cache.dir=$run/cache_$(basename "$select")") ;;
          confirm) target_sets=(--set "data.manifest=$confirm/manifest.yaml"
                                --set "cache.dir=$run/cache_$(basename "$confirm")") ;;
        esac
        [[ -e $dir/$target/per_video.csv ]] && continue
        echo "== $name: eval on $target" >&2
        "$wmfc" "${threads[@]}" --quiet eval -c "$config" "${sets[@]}" "${target_sets[@]}" \
          --set "eval.combinations=$COMBINATIONS" --set "eval.out=$dir/$target" --quantile 0.9 \
          >/dev/null
      done
    done
  done
 done
done
done
done
done
done
done
/usr/bin/python3 "$root/studies/select_detector.py" "$out" --out "$out/choice.json"

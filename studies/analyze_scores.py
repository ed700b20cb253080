#!/usr/bin/python3
"""Why do the trajectory scores separate the classes, or not?

Reads `wmfc eval`'s frame_scores.csv and the simulator's per-frame ground truth (truth/<id>.csv)
and prints, as Markdown:
  1. AUROC of each metric and model under several aggregations of the per-pair scores (the
     detector uses the maximum), each model's own class as the negatives;
  2. how strongly the per-pair scores follow the camera's motion (Spearman correlation with the
     dial's image speed from the ground truth), per class;
  3. where each video's maximum lies: the share of videos whose top-scoring pair is among the
     10 % fastest-moving pairs of that video;
  4. with --per-video (eval's per_video.csv, for the scenarios): per scenario, the median over
     its videos of the trajectory's median and maximum score, success model;
  5. with --latent-cache (the run's cache.dir): AUROC of the latent prediction error divided by
     the persistence error mean((z_{t+1} - z_t)^2) of the same pair, a score with the camera's
     motion divided out;
  6. with --by-second METRIC …: AUROC of each second's mean score (the pairs that end in it),
     from the first second of the trajectory to the last: when in a video the classes differ,
     and in which direction (below 0.5: the positive class scores lower);
  7. with --around-onset METRIC … (and --per-video, for each video's onset and fps): per metric,
     model and class, the median of the pair scores in each second before and after the
     video's onset (the manifest's `onset_s`, when a human observer can tell): when the
     evidence a band can fire on appears, against when the observer sees the class.

Reads wmfc's files through studies/wmfc_outputs.py. Usage (Debian's python3, numpy, scipy,
scikit-learn and yaml):
  /usr/bin/python3 studies/analyze_scores.py --frame-scores runs/paper/256x144/eval/frame_scores.csv \
      --truth data/paper/truth [--per-video runs/paper/256x144/eval/per_video.csv]
      [--latent-cache runs/paper/256x144/cache] [--by-second latent_pred_error]
      [--around-onset frame_stats reader_directed]
"""
import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr
from sklearn.metrics import roc_auc_score

from wmfc_outputs import (DataError, LatentFolder, read_frame_scores, read_per_video,
                          read_truth)

AGGREGATIONS = {
    "max": np.max,
    "q90": lambda s: np.quantile(s, 0.9),
    "mean": np.mean,
    "median": np.median,
    "min": np.min,
}
# (model, negative class, positive class): the detector of `model` should score `positive` higher.
CONTRASTS = [
    ("success", "success", "ood"),
    ("success", "success", "failure"),
    ("failure", "failure", "ood"),
    ("failure", "failure", "success"),
]


def fail(message):
    sys.exit(f"analyze_scores: {message}")


def dial_speed(truth_file):
    """Per frame f ≥ 1: the dial's image motion from f-1 to f in dial radii (centre shift plus
    relative change of the radius), the camera's pan/tilt/zoom speed as the image shows it."""
    rows = read_truth(truth_file)
    speed = {}
    for prev, cur in zip(rows, rows[1:]):
        r0, r1 = float(prev["dial_radius"]), float(cur["dial_radius"])
        shift = math.hypot(float(cur["dial_x"]) - float(prev["dial_x"]),
                           float(cur["dial_y"]) - float(prev["dial_y"]))
        speed[int(cur["frame"])] = shift / max(r1, 1.0) + abs(r1 - r0) / max(r0, 1.0)
    return speed


def auroc_table(table):
    metrics = sorted({m for m, _ in table})
    print("## AUROC by aggregation of the per-pair scores\n")
    header = "| Metric | model: negative vs positive | " + " | ".join(AGGREGATIONS) + " |"
    print(header)
    print("|" + "---|" * (2 + len(AGGREGATIONS)))
    for metric in metrics:
        for model, negative, positive in CONTRASTS:
            videos = table.get((metric, model))
            if not videos:
                continue
            cells = []
            for aggregate in AGGREGATIONS.values():
                labels, values = [], []
                for cls, pairs in videos.values():
                    if cls not in (negative, positive):
                        continue
                    labels.append(1 if cls == positive else 0)
                    values.append(float(aggregate(np.array([s for _, s in pairs]))))
                cells.append(f"{roc_auc_score(labels, values):.3f}"
                             if 0 < sum(labels) < len(labels) else "–")
            print(f"| {metric} | {model}: {negative} vs {positive} | " + " | ".join(cells) + " |")
    print()


def motion_table(table, truth_dir):
    speeds = {}
    print("## Per-pair scores against camera motion\n")
    print("Spearman ρ of the per-pair score with the dial's image speed over all test pairs of a "
          "class; `top pair fast`: share of videos whose maximum-score pair is among that "
          "video's 10 % fastest pairs (10 % by chance).\n")
    print("| Metric | model | class | videos | Spearman ρ | top pair fast |")
    print("|---|---|---|---:|---:|---:|")
    for (metric, model), videos in sorted(table.items()):
        by_class = defaultdict(lambda: ([], [], []))  # scores, speeds, top-pair-is-fast flags
        for vid, (cls, pairs) in videos.items():
            if vid not in speeds:
                truth = truth_dir / f"{vid}.csv"
                if not truth.is_file():
                    fail(f"{truth}: no ground truth for video {vid}")
                speeds[vid] = dial_speed(truth)
            speed = speeds[vid]
            pairs = [(f, s) for f, s in pairs if f in speed]
            if len(pairs) < 10:
                continue
            scores, motion, flags = by_class[cls]
            scores.extend(s for _, s in pairs)
            motion.extend(speed[f] for f, _ in pairs)
            v = np.array([speed[f] for f, _ in pairs])
            top = max(pairs, key=lambda p: p[1])[0]
            flags.append(speed[top] >= np.quantile(v, 0.9))
        for cls, (scores, motion, flags) in sorted(by_class.items()):
            rho = spearmanr(scores, motion).statistic if len(set(motion)) > 1 else float("nan")
            print(f"| {metric} | {model} | {cls} | {len(flags)} | {rho:.2f} | "
                  f"{100 * np.mean(flags):.0f} % |")
    print()


def scenario_table(table, per_video):
    scenario = {row["id"]: row["scenario"] for row in read_per_video(per_video)}
    print("## Per scenario, success model: median over videos of the trajectory's "
          "median / maximum pair score\n")
    metrics = sorted(m for m, model in table if model == "success")
    print("| scenario | videos | " + " | ".join(metrics) + " |")
    print("|---|---:|" + "---:|" * len(metrics))
    names = sorted(set(scenario.values()))
    for name in names:
        cells, count = [], 0
        for metric in metrics:
            videos = table[(metric, "success")]
            pairs = [np.array([s for _, s in p]) for vid, (_, p) in videos.items()
                     if scenario.get(vid) == name]
            count = len(pairs)
            cells.append(f"{np.median([np.median(p) for p in pairs]):.3g} / "
                         f"{np.median([p.max() for p in pairs]):.3g}" if pairs else "–")
        print(f"| {name} | {count} | " + " | ".join(cells) + " |")
    print()


def persistence_table(table, cache_dir):
    folder = LatentFolder(cache_dir)
    persistence = {}
    print("## Latent prediction error over the persistence error\n")
    print("Per pair, mean((ẑ_{t+1} − z_{t+1})²) / mean((z_{t+1} − z_t)²): how much worse the world "
          "model is than predicting no change; AUROC as in the first table (raw score in brackets).\n")
    print("| model: negative vs positive | " + " | ".join(AGGREGATIONS) + " |")
    print("|" + "---|" * (1 + len(AGGREGATIONS)))
    for model, negative, positive in CONTRASTS:
        videos = table.get(("latent_pred_error", model))
        if not videos:
            continue
        cells = []
        for aggregate in AGGREGATIONS.values():
            labels, ratios, raws = [], [], []
            for vid, (cls, pairs) in videos.items():
                if cls not in (negative, positive):
                    continue
                if vid not in persistence:
                    z = folder.latents(vid)
                    z = z.reshape(z.shape[0], -1)
                    persistence[vid] = np.mean((z[1:] - z[:-1]) ** 2, axis=1)
                errors = np.array([s for _, s in sorted(pairs)])
                if len(errors) != len(persistence[vid]):
                    fail(f"video {vid}: {len(errors)} scored pairs but "
                         f"{len(persistence[vid]) + 1} cached latents")
                labels.append(1 if cls == positive else 0)
                ratios.append(float(aggregate(errors / np.maximum(persistence[vid], 1e-12))))
                raws.append(float(aggregate(errors)))
            cells.append(f"{roc_auc_score(labels, ratios):.3f} ({roc_auc_score(labels, raws):.3f})"
                         if 0 < sum(labels) < len(labels) else "–")
        print(f"| {model}: {negative} vs {positive} | " + " | ".join(cells) + " |")
    print()


def by_second_table(table, metrics, truth_dir):
    """AUROC per second of the video, the mean of the pairs whose later frame falls in it."""
    fps = {}
    print("## AUROC of each second's mean pair score\n")
    print("Second s holds the pairs whose later frame lies in [s, s+1) s; below 0.5 the positive "
          "class scores lower than the model's own class.\n")
    rows = []
    for metric in metrics:
        for model, negative, positive in CONTRASTS:
            videos = table.get((metric, model))
            if not videos:
                continue
            by_second = defaultdict(lambda: ([], []))  # second → (labels, means)
            for vid, (cls, pairs) in videos.items():
                if cls not in (negative, positive):
                    continue
                if vid not in fps:
                    fps[vid] = frame_rate(truth_dir / f"{vid}.csv")
                seconds = defaultdict(list)
                for frame, score in pairs:
                    seconds[int(frame // fps[vid])].append(score)
                for second, scores in seconds.items():
                    labels, means = by_second[second]
                    labels.append(1 if cls == positive else 0)
                    means.append(float(np.mean(scores)))
            cells = {second: (f"{roc_auc_score(labels, means):.2f}"
                              if 0 < sum(labels) < len(labels) else "–")
                     for second, (labels, means) in by_second.items()}
            rows.append((f"{metric} | {model}: {negative} vs {positive}", cells))
    if not rows:
        fail(f"--by-second: no scores of {', '.join(metrics)}")
    seconds = sorted({second for _, cells in rows for second in cells})
    print("| Metric | model: negative vs positive | " +
          " | ".join(f"{s}–{s + 1} s" for s in seconds) + " |")
    print("|---|---|" + "---:|" * len(seconds))
    for name, cells in rows:
        print(f"| {name} | " + " | ".join(cells.get(s, "–") for s in seconds) + " |")
    print()


ONSET_SECONDS = range(-5, 6)  # seconds relative to the onset; the ends hold everything beyond


def around_onset_table(table, metrics, per_video):
    """Median pair score per second relative to each video's onset, per metric, model, class."""
    onset, fps = {}, {}
    for row in read_per_video(per_video):
        onset[row["id"]] = float(row["onset_s"])
        fps[row["id"]] = float(row["fps"])
    print("## Pair scores around the onset\n")
    print("Second s holds the pairs whose later frame lies in [s, s+1) s from the video's onset "
          f"(`onset_s`); the first and last columns hold every pair before {ONSET_SECONDS[0]} "
          f"and after {ONSET_SECONDS[-1]} s. Cells: the median pair score (videos).\n")
    rows = []
    for metric in metrics:
        for model in ("success", "failure"):
            by_class = defaultdict(lambda: defaultdict(list))  # class → second → scores
            for vid, (cls, pairs) in table.get((metric, model), {}).items():
                if vid not in onset:
                    raise DataError(f"{per_video}: no row for video {vid} of the frame scores")
                for frame, score in pairs:
                    second = math.floor(frame / fps[vid] - onset[vid])
                    second = min(max(second, ONSET_SECONDS[0]), ONSET_SECONDS[-1])
                    by_class[cls][second].append((vid, score))
            for cls in ("success", "failure", "ood"):
                if cls in by_class:
                    rows.append((f"{metric} | {model} | {cls}", by_class[cls]))
    if not rows:
        fail(f"--around-onset: no scores of {', '.join(metrics)}")
    print("| Metric | model | class | " + " | ".join(f"{s} s" for s in ONSET_SECONDS) + " |")
    print("|---|---|---|" + "---:|" * len(ONSET_SECONDS))
    for name, seconds in rows:
        cells = []
        for second in ONSET_SECONDS:
            values = seconds.get(second, [])
            cells.append(f"{np.median([v for _, v in values]):.2f} ({len({i for i, _ in values})})"
                         if values else "–")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print()


def frame_rate(truth_file):
    """Frames per second of a video, from its ground truth's time column `t`."""
    if not truth_file.is_file():
        fail(f"{truth_file}: no ground truth for this video")
    rows = read_truth(truth_file)
    if len(rows) < 2 or "t" not in rows[0]:
        fail(f"{truth_file}: needs a time column t and two frames")
    step = (float(rows[-1]["t"]) - float(rows[0]["t"])) / (len(rows) - 1)
    if not step > 0:
        fail(f"{truth_file}: its time column t does not increase")
    return round(1.0 / step)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame-scores", required=True, type=Path)
    parser.add_argument("--truth", required=True, type=Path,
                        help="the simulator's truth/ folder (one <id>.csv per video)")
    parser.add_argument("--per-video", type=Path, help="eval's per_video.csv (for scenarios)")
    parser.add_argument("--latent-cache", type=Path,
                        help="the run's latent cache folder (cache.dir), for the persistence ratio")
    parser.add_argument("--by-second", nargs="+", default=[], metavar="METRIC",
                        help="AUROC of each second's mean score for these metrics")
    parser.add_argument("--around-onset", nargs="+", default=[], metavar="METRIC",
                        help="the median pair score in each second around the onset (needs "
                             "--per-video)")
    args = parser.parse_args()
    if args.around_onset and not args.per_video:
        fail("--around-onset needs --per-video (each video's onset and fps)")
    if not args.truth.is_dir():
        fail(f"{args.truth}: not a folder of ground-truth CSVs")
    try:
        table = read_frame_scores(args.frame_scores)
        auroc_table(table)
        motion_table(table, args.truth)
        if args.per_video:
            scenario_table(table, args.per_video)
        if args.latent_cache:
            persistence_table(table, args.latent_cache)
        if args.by_second:
            by_second_table(table, args.by_second, args.truth)
        if args.around_onset:
            around_onset_table(table, args.around_onset, args.per_video)
    except DataError as e:
        fail(e)


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Which statistic of a trajectory's latent prediction errors tells the classes apart? An offline
study of the default world models (the flat net, DESIGN §4) on latent caches.

The detector of eval/decision.h reads a trajectory by the maximum of its per-pair errors
(one-sided) or by its maximum and minimum (two-sided). This study recomputes the errors of both
world models pair by pair and cell by cell of the latent grid, from the cached latents, and
compares other readings of the same errors:
  spatial features of a pair's error map e_t [h, w] (mean squared error over channels per cell):
    full         the mean over the grid: the `latent_pred_error` metric itself
    centre       the mean over the central half of the grid (height and width), where the
                 operator brings the gauge
    outside      the mean over the rest of the grid
    spatial_max  the largest cell error
  trajectory statistics of the per-pair series s_t of one feature:
    one_sided    max_t s_t against the upper threshold (the paper)
    two_sided    max_t s_t and min_t s_t against both thresholds, each tail at (1+q)/2
    window_W     the two-sided test on the causal moving mean of the last W pairs
    change_W     the two-sided test on log(mean of the last W pairs) − log(mean of the pairs
                 before them), W pairs after a warm-up of 10: the errors against the video's own
                 earlier level, which removes the scene's
Thresholds follow the paper's empirical rule on the calibration split of --manifest; the (0,0)
case goes to the larger conformal p-value (two-sided: the nearer tail's, doubled), ties to
success, as in eval/decision.h. The classified videos are the test videos of --eval-manifest
(the selection set of scripts/ablation.sh), so the test split is not read to choose a statistic.
AUROC is that of the maximum and of the negated minimum, each model's own class as the negatives.

With --check FRAME_SCORES (`wmfc eval`'s frame_scores.csv on the --eval-manifest videos), the
recomputed `full` errors are compared with wmfc's own before anything is reported.

Usage (Debian's python3 with python3-torch, numpy and scikit-learn):
  /usr/bin/python3 scripts/trajectory_statistics_study.py --manifest data/paper/manifest.yaml \\
      --cache runs/paper/256x144/cache/<tokenizer>/256x144-skip1-trim100-f32 \\
      --eval-manifest data/select/manifest_test.yaml \\
      --eval-cache runs/paper/256x144/cache_select/<tokenizer>/256x144-skip1-trim100-f32 \\
      --runs runs/paper/256x144 [--check <eval folder>/frame_scores.csv] [--quantile 0.9]
"""
import argparse
import re
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.metrics import roc_auc_score

from analyze_scores import CONTRASTS, LatentFolder, read_frame_scores
from latent_statistics_study import empirical_threshold, hybrid_class, p_value, read_manifest

MODELS = ("success", "failure")
WARM_UP = 10


def fail(message):
    sys.exit(f"trajectory_statistics_study: {message}")


class FlatWorldModel:
    """The flat world model of a run folder (models/world_model.h, bottleneck_width: 0):
    conv_in → depth residual blocks → SiLU → conv_out, residual or direct, history 1."""

    def __init__(self, run):
        checkpoint = run / "best.pt"
        try:
            module = torch.jit.load(str(checkpoint), map_location="cpu")
        except (RuntimeError, ValueError) as e:
            fail(f"{checkpoint}: cannot read the checkpoint ({e})")
        self.p = {name[len("model."):]: value.detach() for name, value in
                  module.named_parameters() if name.startswith("model.")}
        if "conv_in.weight" not in self.p or any(name.startswith("down.") for name in self.p):
            fail(f"{checkpoint}: not a flat world model (bottleneck_width: 0); this study runs "
                 "the default's flat net only")
        self.blocks = len({name.split(".")[1] for name in self.p if name.startswith("blocks.")})
        config = (run / "config.resolved.yaml").read_text()
        history = re.search(r"^\s*history:\s*(\d+)", config, re.M)
        if history and int(history.group(1)) != 1:
            fail(f"{run}: world_model.history {history.group(1)}; this study needs 1")
        residual = re.search(r"^\s*residual:\s*(true|false)", config, re.M)
        if not residual:
            fail(f"{run / 'config.resolved.yaml'}: no world_model.residual")
        self.residual = residual.group(1) == "true"

    def conv(self, name, x):
        return F.conv2d(x, self.p[f"{name}.weight"], self.p[f"{name}.bias"], padding=1)

    def __call__(self, z):
        x = self.conv("conv_in", z)
        for i in range(self.blocks):
            x = x + self.conv(f"blocks.{i}.conv2", F.silu(self.conv(f"blocks.{i}.conv1",
                                                                    F.silu(x))))
        f = self.conv("conv_out", F.silu(x))
        return z + f if self.residual else f


def error_maps(models, folder, videos):
    """{(id, model): [T-1, h, w]} squared error of ẑ_{t+1} per latent cell, mean over channels."""
    maps = {}
    with torch.no_grad():
        for vid in videos:
            z = torch.from_numpy(folder.latents(vid)).float()
            for name, model in models.items():
                maps[(vid, name)] = ((model(z[:-1]) - z[1:]) ** 2).mean(dim=1).numpy()
    return maps


def central(shape):
    h, w = shape
    hh, ww = max(1, round(h / 2)), max(1, round(w / 2))
    mask = np.zeros((h, w), bool)
    mask[(h - hh) // 2:(h - hh) // 2 + hh, (w - ww) // 2:(w - ww) // 2 + ww] = True
    return mask


FEATURES = {
    "full": lambda e: e.mean(axis=(1, 2)),
    "centre": lambda e: e[:, central(e.shape[1:])].mean(axis=1),
    "outside": lambda e: e[:, ~central(e.shape[1:])].mean(axis=1),
    "spatial_max": lambda e: e.reshape(len(e), -1).max(axis=1),
}


def moving_mean(s, w):
    return np.convolve(s, np.ones(w) / w, mode="valid") if len(s) >= w else np.array([s.mean()])


def change(s, w):
    if len(s) < WARM_UP + w:
        return np.array([0.0])
    cumulative = np.concatenate([[0.0], np.cumsum(s)])
    ends = np.arange(WARM_UP + w, len(s) + 1)
    recent = (cumulative[ends] - cumulative[ends - w]) / w
    before = cumulative[ends - w] / (ends - w)
    return np.log(recent + 1e-12) - np.log(before + 1e-12)


# name → (transform of the per-pair series, two-sided)
STATISTICS = {
    "one_sided": (lambda s: s, False),
    "two_sided": (lambda s: s, True),
    "window_5": (lambda s: moving_mean(s, 5), True),
    "window_10": (lambda s: moving_mean(s, 10), True),
    "window_20": (lambda s: moving_mean(s, 20), True),
    "change_10": (lambda s: change(s, 10), True),
}


def extremes(series, transform):
    """{key: (max, min)} of each transformed per-pair series."""
    out = {}
    for key, s in series.items():
        t = transform(s)
        out[key] = (float(t.max()), float(t.min()))
    return out


def classify(calibration, calib_classes, test, test_classes, two_sided, q):
    """Accuracy (%) per class (ood, failure, success) and the (0,0) count under the hybrid rule.
    calibration/test: {(id, model): (max, min)}; *_classes: {id: class} of each set (the two
    data sets share ids)."""
    level = (1 + q) / 2 if two_sided else q
    bands = {}
    for model in MODELS:
        # The lower tail as the upper tail of the negated minima.
        highs = np.array([hi for (v, m), (hi, _) in calibration.items() if m == model and
                          calib_classes[v] == model])
        neg_lows = np.array([-lo for (v, m), (_, lo) in calibration.items() if m == model and
                             calib_classes[v] == model])
        eta_low = -empirical_threshold(neg_lows, level) if two_sided else -np.inf
        bands[model] = (highs, neg_lows, empirical_threshold(highs, level), eta_low)
    correct, total, undecided = Counter(), Counter(), 0
    for vid in sorted({v for v, _ in test}):
        fired, p = {}, {}
        for model, (highs, neg_lows, eta, eta_low) in bands.items():
            hi, lo = test[(vid, model)]
            fired[model] = hi > eta or lo < eta_low
            p_upper = p_value(highs, hi)
            p[model] = min(1.0, 2 * min(p_upper, p_value(neg_lows, -lo))) if two_sided else p_upper
        undecided += not (fired["success"] or fired["failure"])
        decided = hybrid_class(fired["success"], fired["failure"], p["success"], p["failure"])
        total[test_classes[vid]] += 1
        correct[test_classes[vid]] += decided == test_classes[vid]
    return [100.0 * correct[c] / total[c] for c in ("ood", "failure", "success")], undecided


def aurocs(test, classes):
    cells = []
    for model, negative, positive in CONTRASTS:
        pairs = [(classes[v] == positive, hi, -lo) for (v, m), (hi, lo) in test.items()
                 if m == model and classes[v] in (negative, positive)]
        labels = [label for label, _, _ in pairs]
        cells.append(f"{roc_auc_score(labels, [hi for _, hi, _ in pairs]):.2f} / "
                     f"{roc_auc_score(labels, [lo for _, _, lo in pairs]):.2f}")
    return cells


def check(maps, frame_scores):
    table = read_frame_scores(frame_scores)
    compared = 0
    for model in MODELS:
        for vid, (_, pairs) in table.get(("latent_pred_error", model), {}).items():
            if (vid, model) not in maps:
                continue
            ours = maps[(vid, model)].mean(axis=(1, 2))
            theirs = np.array([s for _, s in sorted(pairs)])
            if len(ours) != len(theirs) or not np.allclose(ours, theirs, rtol=1e-4, atol=1e-7):
                fail(f"{frame_scores}: video {vid}, {model} model: the recomputed latent "
                     "prediction errors differ from wmfc's (another model or cache?)")
            compared += 1
    if not compared:
        fail(f"{frame_scores}: no latent_pred_error scores of the classified videos")
    print(f"Recomputed errors agree with {frame_scores} on {compared} trajectories.\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--manifest", required=True, type=Path,
                        help="the data set whose calib split sets the thresholds")
    parser.add_argument("--cache", required=True, type=Path,
                        help="its latent cache folder of one tokenizer and frame key")
    parser.add_argument("--eval-manifest", required=True, type=Path,
                        help="the videos to classify (their test split)")
    parser.add_argument("--eval-cache", required=True, type=Path, help="their latent cache folder")
    parser.add_argument("--runs", required=True, type=Path,
                        help="the folder holding the success/ and failure/ world-model runs")
    parser.add_argument("--check", type=Path, help="wmfc eval's frame_scores.csv to agree with")
    parser.add_argument("--quantile", type=float, default=0.9)
    args = parser.parse_args()
    torch.set_num_threads(1)

    models = {m: FlatWorldModel(args.runs / m) for m in MODELS}
    manifest, evaluated = read_manifest(args.manifest), read_manifest(args.eval_manifest)
    calib = [v for v, c, s, _ in manifest if s == "calib" and c in MODELS]
    tests = [v for v, _, s, _ in evaluated if s == "test"]
    if not calib:
        fail(f"{args.manifest}: no calib videos")
    if not tests:
        fail(f"{args.eval_manifest}: no test videos")
    calib_classes = {v: c for v, c, s, _ in manifest if s == "calib"}
    classes = {v: c for v, c, s, _ in evaluated if s == "test"}
    calib_maps = error_maps(models, LatentFolder(args.cache, "trajectory_statistics_study",
                                                 "--cache"), calib)
    test_maps = error_maps(models, LatentFolder(args.eval_cache, "trajectory_statistics_study",
                                                "--eval-cache"), tests)
    if args.check:
        check(test_maps, args.check)

    counts = Counter(classes[v] for v in tests)
    print(f"Classified: {len(tests)} test videos of {args.eval_manifest} ({counts['ood']} OOD, "
          f"{counts['failure']} failure, {counts['success']} success); thresholds on "
          f"{len(calib)} calib videos of {args.manifest}; q = {args.quantile}, empirical rule.\n")
    print("| feature | statistic | " +
          " | ".join(f"AUROC {m}: {n} vs {p} (max / −min)" for m, n, p in CONTRASTS) +
          " | OOD / Fail / Succ (%) | mean | (0,0) |")
    print("|---|---|" + "---:|" * len(CONTRASTS) + "---|---:|---:|")
    for feature, spatial in FEATURES.items():
        series = {key: spatial(e) for key, e in calib_maps.items()}
        test_series = {key: spatial(e) for key, e in test_maps.items()}
        for name, (transform, two_sided) in STATISTICS.items():
            test_extremes = extremes(test_series, transform)
            accuracy, undecided = classify(extremes(series, transform), calib_classes,
                                           test_extremes, classes, two_sided, args.quantile)
            print(f"| {feature} | {name} | " + " | ".join(aurocs(test_extremes, classes)) +
                  " | " + " / ".join(f"{a:.1f}" for a in accuracy) +
                  f" | {np.mean(accuracy):.1f} | {undecided}/{len(tests)} |")


if __name__ == "__main__":
    main()

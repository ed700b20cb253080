#!/usr/bin/python3
"""Which per-frame latent statistic sees the OOD conditions? An offline study on a latent cache.

For each candidate feature of a latent z_t [C, h, w] (below), each class model fits the mean and
the Ledoit–Wolf covariance of the feature on every frame of its class's training videos, scores
a frame by its squared Mahalanobis distance, and a video by the maximum over frames 1 … T−1 (the
frames the detector's pairs end on). The study prints, as Markdown:
  1. AUROC of the video scores, each model's own class as the negatives (as analyze_scores.py);
  2. the hybrid decision of eval/decision.h at level q (one-sided test, the paper's empirical
     rule η = s_(⌈nq⌉) on the calibration split, the (0,0) tie broken by the larger conformal
     p-value, ties to success): accuracy per class and the number of (0,0) cases;
  3. per scenario, how often each detector fires.

Features (all are spatial pools over h × w, so the camera's motion moves them little):
  flat_pca          the flat latent in its 64-dim PCA subspace (what the `mahalanobis` metric uses)
  channel_moments   per channel: spatial mean and log spatial std                 (2C)
  channel_energy    channel_moments plus per channel the log mean squared spatial
                    difference of neighbouring cells, a sharpness of the latent   (3C)

The classified videos can come from another data set (--eval-manifest/--eval-cache: the
selection set of scripts/ablation.sh), so that the test split is not read to choose a score.

Usage (Debian's python3, numpy and scikit-learn):
  /usr/bin/python3 scripts/latent_statistics_study.py --manifest data/paper/manifest.yaml \
      --cache runs/paper/256x144/cache --eval-manifest data/select/manifest_test.yaml \
      --eval-cache runs/paper/256x144/cache_select [--quantile 0.9]
"""
import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from sklearn.covariance import LedoitWolf
from sklearn.metrics import roc_auc_score

from analyze_scores import CONTRASTS, LatentFolder
from pool_training_videos import LINE, fields


def read_manifest(path):
    """[(id, class, split, scenario)] from the one-video-a-line flow maps that `wmfc synth`
    writes."""
    videos = []
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as e:
        sys.exit(f"latent_statistics_study: {path}: cannot open file ({e.strerror})")
    for line in lines:
        match = LINE.match(line)
        if match:
            video = dict(fields(match.group(2)))
            videos.append((video["id"], video["class"], video["split"], video["scenario"]))
    if not videos:
        sys.exit(f"latent_statistics_study: {path}: no videos")
    return videos


def channel_moments(z):
    flat = z.reshape(z.shape[0], z.shape[1], -1)
    return np.concatenate([flat.mean(axis=2), np.log(flat.std(axis=2) + 1e-6)], axis=1)


def channel_energy(z):
    dx = np.diff(z, axis=3) ** 2
    dy = np.diff(z, axis=2) ** 2
    energy = 0.5 * (dx.mean(axis=(2, 3)) + dy.mean(axis=(2, 3)))
    return np.concatenate([channel_moments(z), np.log(energy + 1e-8)], axis=1)


def flat(z):
    return z.reshape(z.shape[0], -1)


FEATURES = {"flat_pca": flat, "channel_moments": channel_moments, "channel_energy": channel_energy}


class Model:
    """Mean and Ledoit–Wolf precision of one class's training features (PCA first if asked)."""

    def __init__(self, features, pca_dims=0):
        self.mean = features.mean(axis=0)
        centred = features - self.mean
        self.basis = None
        if pca_dims:
            _, _, vt = np.linalg.svd(centred, full_matrices=False)
            self.basis = vt[:pca_dims].T
            centred = centred @ self.basis
        self.precision = LedoitWolf().fit(centred).precision_

    def scores(self, features):
        centred = features - self.mean
        if self.basis is not None:
            centred = centred @ self.basis
        return np.einsum("ij,jk,ik->i", centred, self.precision, centred)


def empirical_threshold(calibration, q):
    ordered = np.sort(calibration)
    return ordered[max(1, math.ceil(len(ordered) * q - 1e-9)) - 1]


def p_value(calibration, score):
    return (1 + np.sum(calibration >= score)) / (len(calibration) + 1)


def hybrid_class(d_success, d_failure, p_success, p_failure):
    """The four-way rule of eval/decision.h: (1,1) → ood, (1,0) → failure, (0,1) → success, (0,0)
    → the class of the larger conformal p-value (ties to success)."""
    if d_success and d_failure:
        return "ood"
    if d_success:
        return "failure"
    if d_failure:
        return "success"
    return "success" if p_success >= p_failure else "failure"


def study(name, manifest, cache, eval_videos, eval_cache, q, scenarios):
    feature = FEATURES[name]
    pca_dims = 64 if name == "flat_pca" else 0
    models, calibration = {}, {}
    for cls in ("success", "failure"):
        train = [feature(cache.latents(v)) for v, c, s, _ in manifest if c == cls and s == "train"]
        models[cls] = Model(np.concatenate(train), pca_dims)
        calibration[cls] = np.array([models[cls].scores(feature(cache.latents(v)))[1:].max()
                                     for v, c, s, _ in manifest if c == cls and s == "calib"])
    scores = {cls: {} for cls in models}
    for vid, _ in eval_videos:
        features = feature(eval_cache.latents(vid))
        for cls, model in models.items():
            scores[cls][vid] = model.scores(features)[1:].max()
    aurocs = []
    for model, negative, positive in CONTRASTS:
        pairs = [(1 if c == positive else 0, scores[model][v]) for v, c in eval_videos
                 if c in (negative, positive)]
        labels, values = zip(*pairs)
        aurocs.append(roc_auc_score(labels, values))
    eta = {cls: empirical_threshold(calibration[cls], q) for cls in models}
    correct, total, undecided = defaultdict(int), defaultdict(int), 0
    fired = defaultdict(lambda: [0, 0, 0])  # scenario → [videos, D_s fired, D_f fired]
    for vid, cls in eval_videos:
        d_s, d_f = (scores[m][vid] > eta[m] for m in ("success", "failure"))
        counts = fired[scenarios[vid]]
        counts[0] += 1
        counts[1] += d_s
        counts[2] += d_f
        undecided += not (d_s or d_f)
        decided = hybrid_class(d_s, d_f, p_value(calibration["success"], scores["success"][vid]),
                               p_value(calibration["failure"], scores["failure"][vid]))
        total[cls] += 1
        correct[cls] += decided == cls
    accuracy = [100.0 * correct[c] / total[c] if total[c] else float("nan")
                for c in ("ood", "failure", "success")]
    return aurocs, accuracy, undecided, fired


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--manifest", required=True, type=Path,
                        help="the data set whose train and calib splits fit the models and bands")
    parser.add_argument("--cache", required=True, type=Path, help="its latent cache (cache.dir)")
    parser.add_argument("--eval-manifest", type=Path,
                        help="the videos to classify (default: the test split of --manifest)")
    parser.add_argument("--eval-cache", type=Path, help="their latent cache (default: --cache)")
    parser.add_argument("--quantile", type=float, default=0.9)
    parser.add_argument("--features", nargs="+", default=list(FEATURES), choices=list(FEATURES))
    args = parser.parse_args()
    manifest = read_manifest(args.manifest)
    cache = LatentFolder(args.cache, "latent_statistics_study", "--cache")
    eval_manifest = read_manifest(args.eval_manifest) if args.eval_manifest else manifest
    eval_cache = (LatentFolder(args.eval_cache, "latent_statistics_study", "--eval-cache")
                  if args.eval_cache else cache)
    eval_videos = [(v, c) for v, c, s, _ in eval_manifest if s == "test"]
    scenarios = {v: scenario for v, _, s, scenario in eval_manifest if s == "test"}
    if not eval_videos:
        sys.exit(f"latent_statistics_study: {args.eval_manifest or args.manifest}: no test videos")

    counts = {c: sum(1 for _, k in eval_videos if k == c) for c in ("ood", "failure", "success")}
    print(f"Classified: {len(eval_videos)} test videos ({counts['ood']} OOD, "
          f"{counts['failure']} failure, {counts['success']} success); q = {args.quantile}, "
          "one-sided, empirical rule.\n")
    print("| feature | " + " | ".join(f"AUROC {m}: {n} vs {p}" for m, n, p in CONTRASTS) +
          " | OOD / Fail / Succ (%) | (0,0) |")
    print("|---|" + "---:|" * len(CONTRASTS) + "---|---:|")
    firing = {}
    for name in args.features:
        aurocs, accuracy, undecided, firing[name] = study(name, manifest, cache, eval_videos,
                                                          eval_cache, args.quantile, scenarios)
        print(f"| {name} | " + " | ".join(f"{a:.3f}" for a in aurocs) + " | " +
              " / ".join(f"{a:.1f}" for a in accuracy) + f" | {undecided}/{len(eval_videos)} |")

    print("\nPer scenario, the share of videos on which the success / failure detector fires "
          "(D_s / D_f, %):\n")
    print("| scenario | videos | " + " | ".join(args.features) + " |")
    print("|---|---:|" + "---|" * len(args.features))
    for scenario in sorted(set(scenarios.values())):
        videos = firing[args.features[0]][scenario][0]
        cells = [f"{100 * firing[n][scenario][1] / videos:.0f} / "
                 f"{100 * firing[n][scenario][2] / videos:.0f}" for n in args.features]
        print(f"| {scenario} | {videos} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

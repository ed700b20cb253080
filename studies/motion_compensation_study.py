#!/usr/bin/python3
"""How much of a frame pair's latent change is the camera's own motion? An offline study on
latent caches and the simulator's truth files.

A world model given the camera's motion (the pan, tilt and zoom a robot commands) could leave
the motion to that input and score what else changes. Before building one, this study asks what
the motion alone explains, with no learning at all. The simulator's truth file gives, per frame,
where the dial is in the image (dial_x, dial_y in video pixels) and its radius: the image motion
that the camera's pan, tilt and zoom cause at the gauge. Per pair (t, t+1) the study maps z_t by
the similarity that takes the dial at t onto the dial at t+1 (scale r_{t+1}/r_t, the shift of the
centre; bilinear on the latent grid) and compares two predictors of z_{t+1}:
  persistence   ẑ = z_t                               (what the residual world models start from)
  compensated   ẑ = z_t moved by the camera's motion  (what a motion-given model starts from)
Each error is the mean over channels and over the cells whose source lies inside the grid.
Reported, per video class and scenario: a video's summed compensated error over its summed
persistence error (below 1: the camera's motion explains that share of the change; the pairs
with most motion weigh most), the same for its largest pair, and the AUROC of each
predictor's trajectory maximum and mean for success against OOD and against failure (a
predictor whose error separates the classes with no model).

Usage (Debian's python3 with python3-torch, numpy and scikit-learn):
  /usr/bin/python3 scripts/motion_compensation_study.py --manifest data/select/manifest_test.yaml \\
      --truth data/select/truth \\
      --cache runs/paper/256x144/cache_select/<tokenizer>/256x144-skip1-trim100-f32
"""
import argparse
import csv
import sys
from collections import defaultdict

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.metrics import roc_auc_score

from analyze_scores import LatentFolder
from latent_statistics_study import read_manifest

CONTRASTS = (("success", "ood"), ("success", "failure"))


def fail(message):
    sys.exit(f"motion_compensation_study: {message}")


def read_dial_track(path):
    """[(x, y, radius)] per frame of a truth file, in video pixels."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: cannot open file ({e.strerror})")
    try:
        return np.array([[float(r["dial_x"]), float(r["dial_y"]), float(r["dial_radius"])]
                         for r in rows])
    except (KeyError, ValueError) as e:
        fail(f"{path}: not a truth file with dial_x, dial_y and dial_radius ({e})")


def pair_errors(z, track, size):
    """Per pair: (persistence error, compensated error). z: [T, C, h, w]; track: [T, 3] in
    video pixels of a frame of `size` (width, height)."""
    z = torch.from_numpy(z)
    before, after = z[:-1], z[1:]
    width, height = size
    scale = track[1:, 2] / track[:-1, 2]
    # affine_grid maps an output location (frame t+1, normalised to [-1, 1]) to its source in
    # frame t: p = (p' - c_{t+1}) / s + c_t, written in normalised coordinates.
    theta = torch.zeros(len(scale), 2, 3, dtype=z.dtype)
    for axis, extent in ((0, width), (1, height)):
        c0, c1 = track[:-1, axis], track[1:, axis]
        theta[:, axis, axis] = torch.from_numpy(1.0 / scale)
        theta[:, axis, 2] = torch.from_numpy(1.0 / scale - 1.0 + 2.0 * (c0 - c1 / scale) / extent)
    grid = F.affine_grid(theta, list(before.shape), align_corners=False)
    moved = F.grid_sample(before, grid, mode="bilinear", padding_mode="border",
                          align_corners=False)
    # The cells whose source lies between the outermost cell centres, where bilinear sampling
    # needs no padding: [P, h, w].
    h, w = z.shape[2], z.shape[3]
    inside = (grid[..., 0].abs() <= 1.0 - 1.0 / w) & (grid[..., 1].abs() <= 1.0 - 1.0 / h)
    weight = inside.to(z.dtype).unsqueeze(1)
    cells = weight.sum(dim=(1, 2, 3)) * z.shape[1]

    def error(predicted):
        return (((predicted - after) ** 2) * weight).sum(dim=(1, 2, 3)) / cells.clamp(min=1)

    keep = cells > 0
    return error(before)[keep].numpy(), error(moved)[keep].numpy()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--manifest", required=True, help="the videos to study (their test split)")
    parser.add_argument("--truth", required=True, help="the simulator's truth/ folder")
    parser.add_argument("--cache", required=True, help="one tokenizer's latent folder")
    parser.add_argument("--frame-size", type=int, nargs=2, default=(640, 360),
                        metavar=("W", "H"), help="the videos' size in pixels (synth.resolution)")
    args = parser.parse_args()

    folder = LatentFolder(args.cache, "motion_compensation_study", "--cache")
    videos = [(v, c, sc) for v, c, s, sc in read_manifest(args.manifest) if s == "test"]
    if not videos:
        fail(f"{args.manifest}: no test videos")
    series = {}
    for vid, _, _ in videos:
        z = folder.latents(vid)
        track = read_dial_track(f"{args.truth}/{vid}.csv")
        if len(track) != len(z):
            fail(f"video {vid}: {len(z)} cached latents but {len(track)} truth frames")
        series[vid] = pair_errors(z, track, args.frame_size)

    print("## Compensated over persistence error (median over the videos, interquartile range)\n")
    print("| scenario | class | videos | summed over the pairs | largest pair |")
    print("|---|---|---:|---|---|")
    by_scenario = defaultdict(list)
    for vid, cls, scenario in videos:
        persistence, compensated = series[vid]
        by_scenario[(scenario, cls)].append((compensated.sum() / persistence.sum(),
                                             compensated.max() / persistence.max()))
    for (scenario, cls), ratios in sorted(by_scenario.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        cells = []
        for column in np.array(ratios).T:
            q1, q2, q3 = np.quantile(column, [0.25, 0.5, 0.75])
            cells.append(f"{q2:.3f} ({q1:.3f}–{q3:.3f})")
        print(f"| {scenario} | {cls} | {len(ratios)} | " + " | ".join(cells) + " |")

    print("\n## AUROC of each predictor's error, no model (the first class as the negatives)\n")
    print("| predictor | aggregation | " + " | ".join(f"{n} vs {p}" for n, p in CONTRASTS) + " |")
    print("|---|---|" + "---:|" * len(CONTRASTS))
    classes = {vid: cls for vid, cls, _ in videos}
    for index, predictor in enumerate(("persistence", "compensated")):
        for name, aggregate in (("max", np.max), ("mean", np.mean)):
            cells = []
            for negative, positive in CONTRASTS:
                chosen = [v for v in series if classes[v] in (negative, positive)]
                labels = [classes[v] == positive for v in chosen]
                scores = [float(aggregate(series[v][index])) for v in chosen]
                cells.append(f"{roc_auc_score(labels, scores):.3f}" if any(labels) and
                             not all(labels) else "–")
            print(f"| {predictor} | {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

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

Reads the manifest, truth files and latents through studies/wmfc_outputs.py. Usage (Debian's
python3 with numpy, scikit-learn and yaml):
  /usr/bin/python3 studies/motion_compensation_study.py --manifest data/select/manifest_test.yaml \\
      --truth data/select/truth \\
      --cache runs/paper/256x144/cache_select/<tokenizer>/256x144-skip1-trim100-f32
"""
import argparse
import sys
from collections import defaultdict

import numpy as np
from sklearn.metrics import roc_auc_score

from wmfc_outputs import DataError, LatentFolder, read_manifest, read_truth

CONTRASTS = (("success", "ood"), ("success", "failure"))


def fail(message):
    sys.exit(f"motion_compensation_study: {message}")


def read_dial_track(path):
    """[(x, y, radius)] per frame of a truth file, in video pixels."""
    rows = read_truth(path)
    try:
        return np.array([[float(r["dial_x"]), float(r["dial_y"]), float(r["dial_radius"])]
                         for r in rows])
    except (KeyError, ValueError) as e:
        fail(f"{path}: not a truth file with dial_x, dial_y and dial_radius ({e})")


def bilinear(grid, x, y):
    """Bilinear samples of grid [P, C, h, w] at the cell coordinates x, y [P, h, w] (cell
    centres at integers), each clamped to the grid first: the edge cells continue outwards."""
    h, w = grid.shape[2], grid.shape[3]
    x, y = np.clip(x, 0, w - 1), np.clip(y, 0, h - 1)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    wx, wy = (x - x0)[:, None], (y - y0)[:, None]
    p = np.arange(len(grid))[:, None, None]

    def at(yy, xx):  # [P, C, h, w]: grid[p, :, yy, xx] for every output cell
        return np.moveaxis(grid[p, :, yy, xx], -1, 1)

    return ((1 - wy) * ((1 - wx) * at(y0, x0) + wx * at(y0, x1)) +
            wy * ((1 - wx) * at(y1, x0) + wx * at(y1, x1)))


def pair_errors(z, track, size):
    """Per pair: (persistence error, compensated error). z: [T, C, h, w]; track: [T, 3] in
    video pixels of a frame of `size` (width, height)."""
    before, after = z[:-1], z[1:]
    h, w = z.shape[2], z.shape[3]
    scale = track[1:, 2] / track[:-1, 2]
    # Each cell of frame t+1 takes its value from where the similarity puts it in frame t:
    # p = (p' - c_{t+1}) / s + c_t, in coordinates normalised to [-1, 1] over the frame (cell
    # centres at (2j + 1) / w - 1, the convention of PyTorch's affine_grid, align_corners=False).
    cells = {}
    for axis, (extent, count) in enumerate(((size[0], w), (size[1], h))):
        c0, c1 = track[:-1, axis], track[1:, axis]
        offset = 1.0 / scale - 1.0 + 2.0 * (c0 - c1 / scale) / extent
        centres = (2.0 * np.arange(count) + 1.0) / count - 1.0
        cells[axis] = centres[None, :] / scale[:, None] + offset[:, None]  # [P, count]
    source_x = np.broadcast_to(cells[0][:, None, :], (len(scale), h, w))
    source_y = np.broadcast_to(cells[1][:, :, None], (len(scale), h, w))
    moved = bilinear(before, ((source_x + 1) * w - 1) / 2, ((source_y + 1) * h - 1) / 2)
    # The cells whose source lies between the outermost cell centres, where bilinear sampling
    # needs no edge values: [P, 1, h, w].
    inside = (np.abs(source_x) <= 1.0 - 1.0 / w) & (np.abs(source_y) <= 1.0 - 1.0 / h)
    weight = inside.astype(z.dtype)[:, None]
    cells = weight.sum(axis=(1, 2, 3)) * z.shape[1]

    def error(predicted):
        return (((predicted - after) ** 2) * weight).sum(axis=(1, 2, 3)) / np.maximum(cells, 1)

    keep = cells > 0
    return error(before)[keep], error(moved)[keep]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--manifest", required=True, help="the videos to study (their test split)")
    parser.add_argument("--truth", required=True, help="the simulator's truth/ folder")
    parser.add_argument("--cache", required=True, help="one tokenizer's latent folder")
    parser.add_argument("--frame-size", type=int, nargs=2, default=(640, 360),
                        metavar=("W", "H"), help="the videos' size in pixels (synth.resolution)")
    args = parser.parse_args()

    try:
        folder = LatentFolder(args.cache)
        videos = [(v["id"], v["class"], v.get("scenario", v["class"]))
                  for v in read_manifest(args.manifest) if v["split"] == "test"]
        if not videos:
            fail(f"{args.manifest}: no test videos")
        series = {}
        for vid, _, _ in videos:
            z = folder.latents(vid)
            track = read_dial_track(f"{args.truth}/{vid}.csv")
            if len(track) != len(z):
                fail(f"video {vid}: {len(z)} cached latents but {len(track)} truth frames")
            series[vid] = pair_errors(z, track, args.frame_size)
    except DataError as e:
        fail(e)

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

#!/usr/bin/python3
"""Histograms of per-trajectory scores, nominal vs OOD, with the conformal threshold (the
paper's distribution figure): one PNG per metric with a panel per model, and a grid of all.

    scripts/plot_distributions.py --per-video runs/x/per_video.csv [--bands runs/x/bands.json]
        [--quantile 0.95] [--metrics latent_pred_error mahalanobis] [--out-dir runs/x]
        [--labels runs/x/accuracy.json]

Colours as in the paper: blue = the model's own (nominal) class, red = OOD, green = the other
known class. The dashed black line is η at --quantile as wmfc wrote it: the threshold the videos
were decided with (per_video.csv), else the one bands.json records; a level neither file holds
is an error. With --bands the calibration scores are drawn as a grey outline. The metrics' names
and order are those of wmfc's tables (--labels, default: accuracy.json beside per_video.csv).
"""
import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import wmfc_plotting as wp  # noqa: E402

MODELS = wp.MODELS
OTHER = {"success": "failure", "failure": "success"}


def trajectory_scores(rows, metric):
    """{model: {class: [score]}} with one score per video (rows repeat per quantile)."""
    seen = set()
    out = {m: {"success": [], "failure": [], "ood": []} for m in MODELS}
    for r in rows:
        if r["metric"] != metric or r["id"] in seen:
            continue
        seen.add(r["id"])
        for m in MODELS:
            out[m][r["class"]].append(wp.number(r["score_" + m]))
    return out


def bins_for(values):
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return None, False
    lo, hi = min(finite), max(finite)
    count = max(10, min(40, 2 * int(math.sqrt(len(finite)))))
    if lo > 0 and hi / lo > 100:
        return [lo * (hi / lo) ** (i / count) for i in range(count + 1)], True
    if hi == lo:
        hi = lo + 1.0
    return [lo + (hi - lo) * i / count for i in range(count + 1)], False


def draw_panel(ax, name, model, scores, eta, calibration, quantile):
    own, other = model, OTHER[model]
    groups = [(own, scores[own], "tab:blue", f"nominal ({own})"),
              ("ood", scores["ood"], "tab:red", "OOD"),
              (other, scores[other], "tab:green", f"{other} (opposite nominal)")]
    values = [v for _, vs, _, _ in groups for v in vs] + list(calibration or [])
    if eta is not None and math.isfinite(eta):
        values.append(eta)
    bins, log = bins_for(values)
    if bins is None:
        ax.text(0.5, 0.5, "no scores", ha="center", va="center", transform=ax.transAxes)
        return
    for _, vs, colour, label in groups:
        if vs:
            ax.hist(vs, bins=bins, alpha=0.45, color=colour, label=f"{label} (n={len(vs)})")
    if calibration:
        ax.hist(calibration, bins=bins, histtype="step", color="0.4", linewidth=1.2,
                label=f"calibration (n={len(calibration)})")
    if eta is not None:
        if math.isfinite(eta):
            ax.axvline(eta, color="black", linestyle="--", linewidth=1.5,
                       label=f"η at q={quantile:g}")
        else:
            ax.text(0.98, 0.95, f"η = +inf at q={quantile:g}", ha="right", va="top",
                    transform=ax.transAxes, fontsize=8)
    if log:
        ax.set_xscale("log")
    ax.set_title(f"{name}: {model} model", fontsize=10)
    ax.set_xlabel("trajectory score (max over frame pairs)")
    ax.set_ylabel("videos")
    ax.legend(fontsize=7)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--per-video", required=True, help="per_video.csv of a wmfc eval run")
    parser.add_argument("--bands", help="bands.json: adds calibration scores (and η at a level "
                                         "per_video.csv does not hold)")
    parser.add_argument("--quantile", type=float, default=0.95,
                        help="level of the threshold line (default: 0.95, as in the paper)")
    parser.add_argument("--metrics", nargs="*", help="metric keys (default: all in the file)")
    parser.add_argument("--out-dir", help="folder for the PNGs (default: that of --per-video)")
    parser.add_argument("--labels", help="an eval table's JSON file with the metric labels "
                                         "(default: accuracy.json beside --per-video)")
    args = parser.parse_args(argv)

    try:
        rows = wp.read_wmfc_csv(args.per_video, "per_video")
        bands = wp.read_bands(args.bands) if args.bands else None
        labels = wp.read_labels(wp.labels_path(args.per_video, args.labels))
        if not rows:
            raise wp.DataError(f"{args.per_video}: no rows")
        metrics = args.metrics or labels.sorted({r["metric"] for r in rows})
        names = {m: labels.label(m) for m in metrics}
        for m in metrics:
            if not any(r["metric"] == m for r in rows):
                raise wp.DataError(f"{args.per_video}: no rows for metric '{m}'")
        etas = {m: wp.decision_thresholds(rows, args.per_video, m, args.quantile, bands, args.bands)
                for m in metrics}
    except wp.DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    out_dir = args.out_dir or os.path.dirname(os.path.abspath(args.per_video))

    grid, axes = plt.subplots(2, len(metrics), figsize=(4.2 * len(metrics), 6.4), squeeze=False)
    written = []
    for col, metric in enumerate(metrics):
        scores = trajectory_scores(rows, metric)
        fig, panels = plt.subplots(1, 2, figsize=(9.5, 3.6))
        for i, model in enumerate(MODELS):
            eta = etas[metric][model][0]
            calibration = None
            if bands and metric in bands["models"][model]["metrics"]:
                calibration = bands["models"][model]["metrics"][metric]["scores"]
            for ax in (panels[i], axes[i][col]):
                draw_panel(ax, names[metric], model, scores[model], eta, calibration,
                           args.quantile)
        fig.tight_layout()
        path = os.path.join(out_dir, f"distributions_{metric}.png")
        wp.save_figure(fig, path)
        plt.close(fig)
        written.append(path)
    grid.tight_layout()
    path = os.path.join(out_dir, "distributions.png")
    wp.save_figure(grid, path)
    written.append(path)
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())

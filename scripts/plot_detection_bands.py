#!/usr/bin/python3
"""Score over time against the conformal threshold for example videos (the paper's
detection-band figure): a column per video, a row per model.

    scripts/plot_detection_bands.py --frame-scores runs/x/frame_scores.csv
        --per-video runs/x/per_video.csv [--bands runs/x/bands.json] [--metric latent_pred_error]
        [--quantile 0.95] [--videos s003 o017] [--out runs/x/detection_bands_latent_pred_error.png]
        [--labels runs/x/accuracy.json]

Each panel shows the per-pair score (thin), its running maximum (thick, what the detector
tests), η (dashed), the human onset k_human (dotted grey) and the detector's first firing k̂
(solid red). A two-sided test adds the running minimum (thick, orange) and the lower threshold
η_lo (dash-dotted). Bands of the statistic `last` (bands.json's `statistic`, with --bands) test
the score itself: no running extremes are drawn, and k̂ is the first pair of the last run
outside the band (none when the video ends inside it). Default videos: the first success and
the first OOD video in the files.
The thresholds are those wmfc wrote: the ones the videos were decided with (per_video.csv), else
the ones bands.json records; a level neither file holds is an error. Bands that compare each
pair with the calibration videos at that pair (bands.json's `reference: pair`, with --bands)
have a threshold per pair: η is drawn as a step line, the order statistic, of the rank
bands.json records, of the calibration videos' statistics at each pair. The metric's name is that
of wmfc's tables (--labels, default: accuracy.json beside per_video.csv).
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


def series(frame_rows, video, metric, model):
    points = [(int(r["pair"]), wp.number(r["time_s"]), wp.number(r["score"]))
              for r in frame_rows
              if r["id"] == video and r["metric"] == metric and r["model"] == model]
    points.sort()
    return [p[1] for p in points], [p[2] for p in points]


def running_max(values):
    out, best = [], -math.inf
    for v in values:
        best = max(best, v)
        out.append(best)
    return out


def running_min(values):
    return [-v for v in running_max([-v for v in values])]


def tests_last_value(bands, metric):
    """Whether the bands test a trajectory's last value (calibration.band_statistic: last)."""
    if bands is None:
        return False
    band = bands.get("models", {}).get("success", {}).get("metrics", {}).get(metric, {})
    return band.get("statistic", "extremes") == "last"


def last_run_start(times, outside):
    """The time of the first pair of the run outside the band that reaches the end, or None."""
    start = None
    for t, out in zip(reversed(times), reversed(outside)):
        if not out:
            break
        start = t
    return start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frame-scores", required=True, help="frame_scores.csv of a wmfc eval run")
    parser.add_argument("--per-video", required=True, help="per_video.csv of the same run")
    parser.add_argument("--bands", help="bands.json, for η when --quantile was not evaluated")
    parser.add_argument("--metric", default="latent_pred_error", help="metric key")
    parser.add_argument("--quantile", type=float, default=0.95, help="level of η (default 0.95)")
    parser.add_argument("--videos", nargs="*", help="video ids (default: a success and an OOD one)")
    parser.add_argument("--out", help="PNG path (default: detection_bands_<metric>.png beside "
                                      "--per-video)")
    parser.add_argument("--labels", help="an eval table's JSON file with the metric labels "
                                         "(default: accuracy.json beside --per-video)")
    args = parser.parse_args(argv)

    try:
        frame_rows = wp.read_wmfc_csv(args.frame_scores, "frame_scores")
        rows = wp.read_wmfc_csv(args.per_video, "per_video")
        bands = wp.read_bands(args.bands) if args.bands else None
    except wp.DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    info = {}
    for r in rows:
        if r["metric"] == args.metric:
            info.setdefault(r["id"], r)
        if r["metric"] == args.metric and wp.same_quantile(wp.number(r["quantile"]), args.quantile):
            info[r["id"]] = r
    scored = sorted({r["id"] for r in frame_rows if r["metric"] == args.metric})
    if not scored:
        print(f"error: {args.frame_scores}: no scores for metric '{args.metric}'", file=sys.stderr)
        return 3
    videos = args.videos
    if not videos:
        videos = []
        for wanted in ("success", "ood"):
            match = [v for v in scored if v in info and info[v]["class"] == wanted]
            if match:
                videos.append(match[0])
        videos = videos or scored[:2]
    for v in videos:
        if v not in scored:
            print(f"error: {args.frame_scores}: no '{args.metric}' scores for video '{v}'",
                  file=sys.stderr)
            return 3

    try:
        thresholds = wp.decision_thresholds(rows, args.per_video, args.metric, args.quantile,
                                            bands, args.bands)
        label = wp.read_labels(wp.labels_path(args.per_video, args.labels)).label(args.metric)
    except wp.DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3

    last = tests_last_value(bands, args.metric)
    fig, axes = plt.subplots(2, len(videos), figsize=(4.6 * len(videos), 5.8), squeeze=False)
    for col, video in enumerate(videos):
        meta = info.get(video)
        for row, model in enumerate(MODELS):
            ax = axes[row][col]
            times, scores = series(frame_rows, video, args.metric, model)
            eta, low = thresholds[model]
            per_pair = None
            if bands is not None:
                try:
                    per_pair = wp.pair_thresholds(bands, args.bands, model, args.metric,
                                                  args.quantile, len(times))
                except wp.DataError as e:
                    print(f"error: {e}", file=sys.stderr)
                    return 3
            # η (and η_lo) of each pair: one value, or the band of each pair.
            etas = [e for e, _ in per_pair] if per_pair else [eta] * len(times)
            lows = [lo for _, lo in per_pair] if per_pair else [low] * len(times)
            if eta is not None and all(math.isfinite(e) for e in etas):
                if per_pair:
                    ax.step(times, etas, where="post", color="black", linestyle="--",
                            linewidth=1.3, label=f"η of each pair at q={args.quantile:g}")
                else:
                    ax.axhline(eta, color="black", linestyle="--", linewidth=1.3,
                               label=f"η at q={args.quantile:g}")
            elif eta is not None:
                ax.text(0.98, 0.95, "η = +inf", ha="right", va="top", transform=ax.transAxes)
            if low is not None and all(math.isfinite(lo) for lo in lows):
                if per_pair:
                    ax.step(times, lows, where="post", color="black", linestyle="-.",
                            linewidth=1.3, label="η_lo")
                else:
                    ax.axhline(low, color="black", linestyle="-.", linewidth=1.3, label="η_lo")
            above = (lambda i, v: etas[i] is not None and v > etas[i])
            below = (lambda i, v: lows[i] is not None and v < lows[i])
            if last:  # the detector tests each pair's own value
                ax.plot(times, scores, color="tab:blue", linewidth=2.0, label="pair score")
                k_hat = last_run_start(times, [above(i, v) or below(i, v)
                                               for i, v in enumerate(scores)])
            else:
                peak = running_max(scores)
                ax.plot(times, scores, color="tab:blue", linewidth=0.8, alpha=0.6,
                        label="pair score")
                ax.plot(times, peak, color="tab:blue", linewidth=2.0, label="running max")
                outside = [above(i, m) for i, m in enumerate(peak)]
                if low is not None:
                    trough = running_min(scores)
                    ax.plot(times, trough, color="tab:orange", linewidth=2.0, label="running min")
                    outside = [o or below(i, m) for i, (o, m) in enumerate(zip(outside, trough))]
                if per_pair:  # a band that changes per pair: the last run outside, as wmfc
                    k_hat = last_run_start(times, outside)
                else:
                    fired = [t for t, o in zip(times, outside) if o]
                    k_hat = fired[0] if fired else None
            if k_hat is not None:
                ax.axvline(k_hat, color="tab:red", linewidth=1.5, label=f"k̂ = {k_hat:.2f} s")
            if meta is not None:
                ax.axvline(wp.number(meta["onset_s"]), color="0.5", linestyle=":", linewidth=1.5,
                           label="k_human")
            title = f"{video}"
            if meta is not None:
                title += f" ({meta['class']}) with {model} model"
                if row == 0:
                    title += f"\ndecision: {meta['decision_at_detection']}"
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("time (s)")
            ax.set_ylabel(label)
            ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.per_video)),
                                   f"detection_bands_{args.metric}.png")
    wp.save_figure(fig, out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

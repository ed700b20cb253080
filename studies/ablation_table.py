#!/usr/bin/python3
"""The ablation table of studies/ablation.sh, in Markdown on stdout.

    studies/ablation_table.py [--on SET] RUNS [VARIANT ...]   (default: every folder of RUNS)

SET is the classified set: select (the default) or confirm (WMFC_CONFIRM of ablation.sh).
Per variant (a folder RUNS/<name> with success/, failure/, one_sided/SET/, two_sided/SET/):
  - the latent error of each world model over that of persistence on the calibration pairs of
    its own class and of the other (predictors_latent_calib.json): < 1 beats persistence;
  - training time of both models;
  - per test (one-sided, two-sided) and for the latent prediction error at q = 0.90: the
    accuracies OOD (Total), Fail (Total), Succ (Total) and the (0,0) count on that set;
  - the best metric of that run by the mean of the three accuracies, and the frame-statistics
    baseline's mean.
Reads wmfc's files through studies/wmfc_outputs.py.
"""
import argparse
import os
import sys

from wmfc_outputs import DataError, read_accuracy, read_predictors

QUANTILE = "0.9"
MAIN_METRIC = "latent_pred_error"
BASELINE = "frame_stats"


def ratios(run, model):
    report = read_predictors(os.path.join(run, model, "predictors_latent_calib.json"))
    by_class = {row["data"]: row["latent_ratio"] for row in report["rows"]}
    other = "failure" if model == "success" else "success"
    return by_class.get(model), by_class.get(other)


def accuracy(run, test, on):
    path = os.path.join(run, test, on, "accuracy.csv")
    if not os.path.exists(path):
        return None
    rows = [r for r in read_accuracy(path) if float(r["quantile"]) == float(QUANTILE)]
    out = {}
    for r in rows:
        acc = [float(r[k]) for k in ("ood_total", "fail_total", "succ_total")]
        out[r["metric"]] = (acc, int(r["undecided"]), int(r["videos"]))
    return out


def seconds(run, model):
    try:
        with open(os.path.join(run, model, "train_seconds.txt")) as f:
            return int(f.read().strip())
    except OSError:
        return None


def fmt_ratio(x):
    return "–" if x is None else f"{x:.3f}"


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--on", default="select", choices=["select", "confirm"])
    parser.add_argument("runs")
    parser.add_argument("variants", nargs="*")
    args = parser.parse_args(argv[1:])
    runs = args.runs
    names = args.variants or sorted(
        d for d in os.listdir(runs) if os.path.isdir(os.path.join(runs, d))
    )
    try:
        table(runs, names, args.on)
    except DataError as e:
        sys.exit(f"ablation_table: {e}")


def table(runs, names, on):
    print(
        "| variant | success model: own / other | failure model: own / other | train s "
        "| test | latent pred. error OOD / Fail / Succ | (0,0) | best metric (mean) | baseline mean |"
    )
    print("|---|---|---|---:|---|---|---:|---|---:|")
    for name in names:
        run = os.path.join(runs, name)
        s_own, s_other = ratios(run, "success")
        f_own, f_other = ratios(run, "failure")
        times = [seconds(run, m) for m in ("success", "failure")]
        total = None if None in times else sum(times)
        for test in ("one_sided", "two_sided"):
            acc = accuracy(run, test, on)
            if acc is None:
                continue
            main_acc, undecided, videos = acc[MAIN_METRIC]
            best = max(acc.items(), key=lambda kv: (sum(kv[1][0]), -kv[1][1]))
            base = sum(acc[BASELINE][0]) / 3
            print(
                f"| {name} | {fmt_ratio(s_own)} / {fmt_ratio(s_other)} "
                f"| {fmt_ratio(f_own)} / {fmt_ratio(f_other)} | {total if total is not None else '–'} "
                f"| {test.replace('_', '-')} | {' / '.join(f'{a:.1f}' for a in main_acc)} "
                f"| {undecided}/{videos} | {best[0]} ({sum(best[1][0]) / 3:.1f}) | {base:.1f} |"
            )


if __name__ == "__main__":
    main(sys.argv)

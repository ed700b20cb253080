#!/usr/bin/python3
"""Prints the verdict of one `wmfc eval` (its verdict.json, eval/summary.h) for a reader: the
configured detector's accuracy per class at the lowest quantile evaluated, the videos left
undecided, and the frame-statistics baseline and the ceiling beside it where the file has them.

    scripts/print_verdict.py EVAL_DIR/verdict.json

Standard library only. A missing or unreadable file is an error naming it (exit 2).
"""
import json
import sys


def accuracies(d):
    def pct(key):
        value = d.get(key)
        return "-" if value is None else f"{value:.1f}"
    text = f"OOD {pct('ood_total')} / Fail {pct('fail_total')} / Succ {pct('succ_total')} %"
    return text + (f" (mean {d['mean']:.1f})" if d.get("mean") is not None else "")


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__.split("\n\n")[1])
    path = argv[1]
    try:
        with open(path, encoding="utf-8") as f:
            v = json.load(f)
        if v.get("kind") != "wmfc-verdict":
            raise ValueError("not a wmfc verdict file")
        test = v["test"].replace("_", "-")
        window = v.get("band_window", 1)  # absent in verdicts written before band windows
        band = f"{v['band']} band" + (f" over {window}-pair means" if window > 1 else "")
        # Absent in verdicts written before band statistics: the extremes.
        if v.get("band_statistic", "extremes") == "last":
            band += ", the last value"
        # Absent in verdicts written before band references: the whole trajectory's.
        if v.get("band_reference", "trajectory") == "pair":
            band += ", each pair against the calibration videos at that pair"
        line = (f"The detector (eval.detector: {v['detector']}, {band}, {test} test) "
                f"at q = {v['quantile']:.2f}: {accuracies(v)}; {v['undecided']} of "
                f"{v['videos']} videos inside both bands (undecided).")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        print(f"print_verdict.py: {path}: {e}", file=sys.stderr)
        return 2
    print(line)
    if v.get("baseline"):
        print(f"Frame-statistics baseline, calibrated and decided the same way: "
              f"{accuracies(v['baseline'])}.")
    if v.get("ceiling"):
        print(f"Ceiling (a supervised classifier that has seen OOD videos): "
              f"{accuracies(v['ceiling'])}.")
    print(f"(from {path})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

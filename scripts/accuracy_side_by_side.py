#!/usr/bin/python3
"""Accuracy of two runs side by side, like the paper's main (512x288) and appendix (256x144) tables.

Reads the accuracy.csv files `wmfc eval` writes and prints, per quantile found in both, one
Markdown table with the Total columns of each run next to each other. The metrics' names are
those wmfc wrote in the accuracy.json beside the first accuracy.csv.

Usage:
  /usr/bin/python3 scripts/accuracy_side_by_side.py \
      512x288=runs/paper/512x288/eval/accuracy.csv 256x144=runs/paper/256x144/eval/accuracy.csv
"""
import os
import sys

from wmfc_plotting import DataError, read_labels, read_wmfc_csv

COLUMNS = [("ood_total", "OOD (Total)"), ("fail_total", "Fail (Total)"),
           ("succ_total", "Succ (Total)")]


def read(path):
    """{quantile: {metric: row}}, metrics in file order."""
    table = {}
    try:
        for row in read_wmfc_csv(path, "accuracy"):
            table.setdefault(row["quantile"], {})[row["metric"]] = row
    except (DataError, KeyError) as e:
        sys.exit(f"accuracy_side_by_side: {path}: not a readable accuracy.csv ({e})")
    if not table:
        sys.exit(f"accuracy_side_by_side: {path}: no rows")
    return table


def main():
    runs = []
    for arg in sys.argv[1:]:
        label, sep, path = arg.partition("=")
        if not sep or not label or not path:
            sys.exit(f"accuracy_side_by_side: expected LABEL=accuracy.csv, got '{arg}'")
        runs.append((label, read(path)))
    if len(runs) < 2:
        sys.exit("accuracy_side_by_side: give two or more LABEL=accuracy.csv arguments")
    first = runs[0][1]
    first_csv = sys.argv[1].partition("=")[2]
    try:  # accuracy.json: the same tables with each metric's label, beside accuracy.csv
        labels = read_labels(os.path.join(os.path.dirname(os.path.abspath(first_csv)),
                                          "accuracy.json"))
        for table in first.values():
            for metric in table:
                labels.label(metric)
    except DataError as e:
        sys.exit(f"accuracy_side_by_side: {e}")
    for quantile in first:
        if not all(quantile in t for _, t in runs):
            continue
        print(f"### Accuracy (%) at q = {float(quantile):.2f}\n")
        head = ["Metric"] + [f"{name} {label}" for _, name in COLUMNS for label, _ in runs]
        print("| " + " | ".join(head) + " |")
        print("|---|" + "---:|" * (len(head) - 1))
        for metric in first[quantile]:
            cells = [labels.label(metric)]
            for key, _ in COLUMNS:
                for _, table in runs:
                    row = table[quantile].get(metric)
                    cells.append(f"{float(row[key]):.2f}" if row and row[key] != "" else "–")
            print("| " + " | ".join(cells) + " |")
        print()


if __name__ == "__main__":
    main()

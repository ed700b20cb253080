#!/usr/bin/python3
"""Choosing the default detector without the test split or a left-out OOD condition.

    studies/select_detector.py RUNS [--quantile 0.9] [--out FILE]

RUNS holds one folder per detector configuration (a calibration: band shape, test), each with
`wmfc eval` outputs on three data sets of the same site: select/ (the selection set), test/ (the
main data set's test split) and, optionally, confirm/ (the confirmation set), each with its
per_video.csv and accuracy.json. A candidate is a configuration and one of its metrics.

  1. On the selection set only, the candidate with the highest mean of OOD (Total), Fail (Total)
     and Succ (Total) at the level, ties broken by fewer (0,0) decisions, then by name: the
     default. Its accuracies on the test split and the confirmation set are reported once.
  2. Leave one condition out: for each OOD scenario of the selection set, the choice made again
     with that scenario's videos removed from the selection set, and the chosen candidate's OOD
     accuracy on that scenario's videos of the test split (and confirmation set): how a choice
     carries to an OOD condition that played no part in it.

Every decision is wmfc's (per_video.csv's column of the readout accuracy.json names); this script
only counts them. Reads wmfc's files through studies/wmfc_outputs.py.
"""
import argparse
import json
import os
import sys
from collections import defaultdict

from wmfc_outputs import CLASSES, DataError, read_per_video, write_json

SETS = ("select", "test", "confirm")


def decision_column(folder):
    path = os.path.join(folder, "accuracy.json")
    try:
        with open(path) as f:
            readout = json.load(f)["readout"]
    except (OSError, ValueError, KeyError) as e:
        raise DataError(f"{path}: cannot read the readout ({e})")
    if readout not in ("end", "detection"):
        raise DataError(f"{path}: unknown readout '{readout}'")
    return "decision_at_" + readout


def read_decisions(folder, quantile):
    """{metric: [(class, scenario, decision, undecided)]} of one eval folder at `quantile`."""
    column = decision_column(folder)
    path = os.path.join(folder, "per_video.csv")
    out = defaultdict(list)
    for row in read_per_video(path):
        if abs(float(row["quantile"]) - quantile) > 1e-9:
            continue
        out[row["metric"]].append((row["class"], row["scenario"], row[column],
                                   row["undecided"] in ("1", "true")))
    if not out:
        raise DataError(f"{path}: no decisions at q = {quantile}")
    return dict(out)


def accuracies(rows):
    """Per class the share (%) of its videos decided as that class, their mean over the classes
    present, and the (0,0) share (%)."""
    hits, totals = defaultdict(int), defaultdict(int)
    for cls, _, decision, _ in rows:
        totals[cls] += 1
        hits[cls] += decision == cls
    per_class = {c: 100.0 * hits[c] / totals[c] for c in CLASSES if totals[c]}
    mean = sum(per_class.values()) / len(per_class) if per_class else float("nan")
    undecided = 100.0 * sum(r[3] for r in rows) / len(rows) if rows else float("nan")
    return per_class, mean, undecided


def choose(candidates, keep=lambda row: True):
    """The best candidate on the selection set (rows filtered by `keep`)."""
    ranked = []
    for name, sets in candidates.items():
        _, mean, undecided = accuracies([r for r in sets["select"] if keep(r)])
        ranked.append((-mean, undecided, name))
    ranked.sort()
    return ranked[0][2]


def load(runs, quantile):
    """{"config/metric": {set: rows}} over the configuration folders of RUNS."""
    candidates = {}
    configs = sorted(d for d in os.listdir(runs) if os.path.isdir(os.path.join(runs, d)))
    if not configs:
        raise DataError(f"{runs}: no configuration folders")
    for config in configs:
        per_set = {}
        for name in SETS:
            folder = os.path.join(runs, config, name)
            if os.path.isdir(folder):
                per_set[name] = read_decisions(folder, quantile)
            elif name != "confirm":
                raise DataError(f"{folder}: missing (every configuration needs select/ and test/)")
        for metric in per_set["select"]:
            candidates[f"{config}/{metric}"] = {s: rows[metric] for s, rows in per_set.items()
                                                if metric in rows}
    return candidates


def percent(x):
    return "–" if x is None or x != x else f"{x:.1f}"


def row_text(name, rows):
    per_class, mean, undecided = accuracies(rows)
    return (f"| {name} | {percent(per_class.get('ood'))} | {percent(per_class.get('failure'))} | "
            f"{percent(per_class.get('success'))} | {percent(mean)} | {percent(undecided)} |")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs")
    parser.add_argument("--quantile", type=float, default=0.9)
    parser.add_argument("--out", help="the choice as JSON (kind wmfc-detector-choice)")
    args = parser.parse_args(argv)
    try:
        candidates = load(args.runs, args.quantile)
    except DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    header = ("| candidate | OOD (Total) | Fail (Total) | Succ (Total) | mean | (0,0) % |\n"
              "|---|---:|---:|---:|---:|---:|")
    print(f"### Selection set, q = {args.quantile}\n\n{header}")
    order = sorted(candidates, key=lambda n: -accuracies(candidates[n]["select"])[1])
    for name in order:
        print(row_text(name, candidates[name]["select"]))
    chosen = choose(candidates)
    print(f"\nChosen on the selection set: **{chosen}**\n")
    for name in ("test", "confirm"):
        if name in candidates[chosen]:
            print(f"### {chosen} on the {name} set\n\n{header}")
            print(row_text(chosen, candidates[chosen][name]) + "\n")

    scenarios = sorted({r[1] for r in candidates[chosen]["select"] if r[0] == "ood"})
    print("### Leave one OOD condition out\n")
    print("| left out | chosen without it | its OOD (Total) on that condition, test | confirm |")
    print("|---|---|---:|---:|")
    left_out = {}
    for scenario in scenarios:
        pick = choose(candidates, keep=lambda r, s=scenario: not (r[0] == "ood" and r[1] == s))
        result = {"chosen": pick}
        for name in ("test", "confirm"):
            rows = [r for r in candidates[pick].get(name, []) if r[0] == "ood" and r[1] == scenario]
            result[name] = accuracies(rows)[0].get("ood") if rows else None
        left_out[scenario] = result
        print(f"| {scenario} | {pick} | {percent(result['test'])} | "
              f"{percent(result['confirm'])} |")

    if args.out:
        doc = {"kind": "wmfc-detector-choice", "quantile": args.quantile, "chosen": chosen,
               "sets": {}, "left_out": left_out}
        for name, rows in candidates[chosen].items():
            per_class, mean, undecided = accuracies(rows)
            doc["sets"][name] = {"per_class": per_class, "mean": mean, "undecided": undecided}
        write_json(args.out, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

#!/usr/bin/env python3
"""A manifest with more training videos, for the data-scale rows of scripts/ablation.sh.

    scripts/pool_training_videos.py DATA SELECT [MORE ...] OUT

Writes OUT/manifest.yaml: every video of DATA/manifest.yaml as it is (its train, val, calib and
test splits unchanged), plus the success and failure videos of the train, val and calib splits
of SELECT/manifest.yaml (a data set of the same simulator with another seed), moved to the train
split, their ids prefixed with "<SELECT folder name>_" so that they do not collide with DATA's in
the latent cache. SELECT's test videos are left out: the ablation classifies them. Each further
data set MORE adds its train, val and calib videos the same way. A manifest's paths must stay
inside its folder, so OUT holds links, OUT/data → DATA, OUT/selection → SELECT and OUT/selection2, … →
MORE, and the paths go through them.
Reads the one-video-a-line flow maps that `wmfc synth` writes. Standard library only.
"""
import os
import re
import sys

LINE = re.compile(r"^(\s*- \{)(.*)\}\s*$")


def fields(body):
    return [part.split(": ", 1) for part in re.split(r", (?=\w+: )", body)]


def rewrite(line, link, id_prefix="", split=None):
    match = LINE.match(line)
    if not match:
        return line
    parts = []
    for key, value in fields(match.group(2)):
        if key == "id":
            value = id_prefix + value
        elif key == "path":
            value = f"{link}/{value}"
        elif key == "split" and split is not None:
            value = split
        parts.append(f"{key}: {value}")
    return match.group(1) + ", ".join(parts) + "}\n"


def value_of(line, key):
    match = LINE.match(line)
    return dict(fields(match.group(2))).get(key) if match else None


def main(argv):
    if len(argv) < 4:
        sys.exit(__doc__)
    data, *selections, out = (os.path.abspath(a) for a in argv[1:])
    with open(os.path.join(data, "manifest.yaml")) as f:
        data_lines = f.readlines()
    os.makedirs(out, exist_ok=True)
    links = ["selection"] + [f"selection{i}" for i in range(2, len(selections) + 1)]
    for link, target in [("data", data)] + list(zip(links, selections)):
        path = os.path.join(out, link)
        if os.path.islink(path):
            os.remove(path)
        os.symlink(os.path.relpath(target, out), path)
    lines = [rewrite(line, "data") for line in data_lines]
    pooled = []
    for link, select in zip(links, selections):
        with open(os.path.join(select, "manifest.yaml")) as f:
            select_lines = f.readlines()
        prefix = os.path.basename(select.rstrip("/")) + "_"
        more = [rewrite(line, link, prefix, "train") for line in select_lines
                if value_of(line, "split") in ("train", "val", "calib")
                and value_of(line, "class") in ("success", "failure")]
        if not more:
            sys.exit(f"{select}/manifest.yaml: no train, val or calib videos")
        pooled += more
    target = os.path.join(out, "manifest.yaml")
    with open(target + ".tmp", "w") as f:
        f.writelines(lines + pooled)
    os.replace(target + ".tmp", target)
    count = {c: sum(f"class: {c}," in line for line in pooled) for c in ("success", "failure")}
    print(f"{target}: {len(pooled)} more training videos "
          f"({count['success']} success, {count['failure']} failure)", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv)

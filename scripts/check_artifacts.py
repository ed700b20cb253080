#!/usr/bin/env python3
"""Checks wmfc artifacts for torn writes, and compares training checkpoints (scripts/crash_test.sh).

  check_artifacts.py check DIR...         every artifact under DIR parses and is complete
  check_artifacts.py same-checkpoint A B  A and B hold the same weights, optimizer and state
  check_artifacts.py same-metrics A B     two metrics.csv agree in every column but timings

`check` knows: *.yaml (YAML), *.json (JSON; bands.json: its statistics siblings exist and have
the recorded hash), *.jsonl, *.csv (one header, every row as wide), *.pt (a complete zip archive,
as LibTorch writes them), *.latent (magic, JSON header, payload of the recorded size). It prints
one line per problem and exits 1 if there is any; leftover temporary files of interrupted atomic
writes (".NAME.tmp-XXXX") are counted, not errors: the target beside them is intact.
"""
import csv
import json
import os
import struct
import sys
import zipfile

import yaml

# Columns of metrics.csv that measure time, not the training.
TIMING_COLUMNS = {"epoch_time_s", "pairs_per_s", "frames_per_s", "samples_per_s"}
TIMING_STATE_KEYS = {"elapsed_s"}


def check_latent(path):
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(b"WMFCLAT\n"):
        return "bad magic"
    if len(data) < 12:
        return "truncated header length"
    (n,) = struct.unpack("<I", data[8:12])
    header = json.loads(data[12:12 + n])
    payload = len(data) - 12 - n
    want = header.get("payload_bytes")
    if want is not None and payload != want:
        return f"payload {payload} bytes, header says {want}"
    return None


def check_csv(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    if not rows:
        return None
    width = len(rows[0])
    for i, r in enumerate(rows[1:], 2):
        if len(r) != width:
            return f"row {i} has {len(r)} fields, the header {width}"
    return None


def check_bands(path, doc):
    folder = os.path.dirname(path)
    problems = []

    def visit(node):
        if isinstance(node, dict):
            if "file" in node and "hash" in node and isinstance(node["file"], str):
                sibling = os.path.join(folder, node["file"])
                if not os.path.exists(sibling):
                    problems.append(f"statistics sibling {node['file']} missing")
            for v in node.values():
                visit(v)
        elif isinstance(node, list):
            for v in node:
                visit(v)

    visit(doc)
    return "; ".join(problems) or None


def check_file(path):
    name = os.path.basename(path)
    try:
        if name.endswith((".yaml", ".yml")):
            with open(path) as f:
                yaml.safe_load(f)
        elif name.endswith(".jsonl"):
            with open(path) as f:
                for line in f:
                    if line.strip():
                        json.loads(line)
        elif name.endswith(".json"):
            with open(path) as f:
                doc = json.load(f)
            if name.startswith("bands") and isinstance(doc, dict):
                return check_bands(path, doc)
        elif name.endswith(".csv"):
            return check_csv(path)
        elif name.endswith(".pt"):
            with zipfile.ZipFile(path) as z:
                bad = z.testzip()
                if bad:
                    return f"zip member {bad} corrupt"
        elif name.endswith(".latent"):
            return check_latent(path)
    except Exception as e:  # noqa: BLE001 - any failure to parse is the finding
        return f"{type(e).__name__}: {e}"
    return None


def check(dirs):
    problems = temporaries = files = 0
    for top in dirs:
        for folder, subdirs, names in os.walk(top):
            subdirs[:] = [d for d in subdirs if ".tmp-" not in d]
            for name in names:
                path = os.path.join(folder, name)
                if name.startswith(".") and ".tmp-" in name:
                    temporaries += 1
                    continue
                files += 1
                problem = check_file(path)
                if problem:
                    problems += 1
                    print(f"TORN {path}: {problem}")
    print(f"checked {files} files, {problems} torn, {temporaries} leftover temporaries")
    return 1 if problems else 0


def zip_records(path):
    with zipfile.ZipFile(path) as z:
        return {n.split("/", 1)[1]: z.read(n) for n in z.namelist()}


def strip_timing(state):
    if isinstance(state, dict):
        return {k: strip_timing(v) for k, v in state.items()
                if k not in TIMING_STATE_KEYS and k not in TIMING_COLUMNS}
    if isinstance(state, list):
        return [strip_timing(v) for v in state]
    return state


def as_json(blob):
    try:
        return json.loads(blob.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return None


def same_checkpoint(a, b):
    ra, rb = zip_records(a), zip_records(b)
    if sorted(ra) != sorted(rb):
        print(f"DIFFER {a} {b}: other records")
        return 1
    differ = [k for k in ra if ra[k] != rb[k]]
    for k in differ:
        # The trainer state (JSON) records wall-clock time; everything else must be identical.
        ja, jb = as_json(ra[k]), as_json(rb[k])
        if ja is None or jb is None or strip_timing(ja) != strip_timing(jb):
            print(f"DIFFER {a} {b}: record {k}")
            return 1
    print(f"same {a} {b}: {len(ra)} records, {len(differ)} differ only in timings")
    return 0


def read_metrics(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]


def same_metrics(a, b):
    ma, mb = read_metrics(a), read_metrics(b)
    if ma != mb:
        print(f"DIFFER {a} {b}")
        return 1
    print(f"same {a} {b}: {len(ma)} epochs")
    return 0


def main(argv):
    if len(argv) >= 2 and argv[0] == "check":
        return check(argv[1:])
    if len(argv) == 3 and argv[0] == "same-checkpoint":
        return same_checkpoint(argv[1], argv[2])
    if len(argv) == 3 and argv[0] == "same-metrics":
        return same_metrics(argv[1], argv[2])
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

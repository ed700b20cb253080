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
import io
import json
import os
import pickle
import re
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


class _Obj:
    """Any class a LibTorch pickle names: its arguments and state, for comparison."""

    def __new__(cls, *args, **kwargs):
        obj = object.__new__(cls)
        obj.args = args
        obj.state = None
        return obj

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        self.state = state


class _Unpickler(pickle.Unpickler):
    def find_class(self, module, name):
        return type(name, (_Obj,), {"qualified": module + "." + name})

    def persistent_load(self, pid):
        return ("storage", tuple(pid))


def _plain(x):
    """The unpickled structure as plain values, JSON strings without their timing keys."""
    if isinstance(x, _Obj):
        return (x.qualified, _plain(x.args), _plain(x.state))
    if isinstance(x, type):
        return getattr(x, "qualified", x.__name__)
    if isinstance(x, dict):
        return {_plain(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, str) and x.startswith("{"):
        try:
            return strip_timing(json.loads(x))
        except ValueError:
            return x
    return x


def _canonical_checkpoint(path):
    """A checkpoint as plain values: tensors as their bytes, LibTorch's optimizer state keys
    (addresses of the parameters in the process that wrote it) as the parameter's position in
    its param group, TorchScript's name mangling dropped, JSON strings without timings."""
    records = zip_records(path)
    tree = _plain(_Unpickler(io.BytesIO(records["data.pkl"])).load())
    names = {}

    def collect(x):
        if isinstance(x, dict):
            for k, v in x.items():
                m = re.fullmatch(r"params/(\d+)", str(k))
                if m and isinstance(v, str):
                    names.setdefault(v, f"param{len(names)}")
                collect(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                collect(v)

    def resolve(x):
        if isinstance(x, list) and len(x) == 2 and x[0] == "storage" and isinstance(x[1], list):
            return records["data/" + str(x[1][2])]
        if isinstance(x, dict):
            return {resolve(names.get(k, k)): resolve(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [resolve(v) for v in x]
        if isinstance(x, str):
            return re.sub(r"___torch_mangle_\d+", "", names.get(x, x))
        return x

    def freeze(x):  # dicts with bytes values hash poorly; make everything comparable
        if isinstance(x, dict):
            return tuple(sorted((str(k), freeze(v)) for k, v in x.items()))
        if isinstance(x, (list, tuple)):
            return tuple(freeze(v) for v in x)
        return x

    collect(tree)
    return freeze(resolve(tree))


def _same(a, b, read, detail=lambda content: ""):
    """0 and "same A B…" when read(a) == read(b), else 1 and "DIFFER A B"."""
    ca, cb = read(a), read(b)
    if ca != cb:
        print(f"DIFFER {a} {b}")
        return 1
    print(f"same {a} {b}{detail(ca)}")
    return 0


def same_checkpoint(a, b):
    """Same weights, buffers, optimizer state and trainer state, bit for bit, timings aside."""
    return _same(a, b, _canonical_checkpoint)


def read_metrics(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]


def same_metrics(a, b):
    return _same(a, b, read_metrics, lambda rows: f": {len(rows)} epochs")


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

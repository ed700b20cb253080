"""What wmfc writes, read for the studies (studies/README.md); the one place they read it from.

    read_per_video(path), read_frame_scores(path), read_accuracy(path)   eval's CSV files
    read_predictors(path)                 `wmfc predictors`' JSON report
    read_manifest(path), write_manifest(path, videos), split_manifest(folder, split)
    read_truth(path)                      the simulator's truth/<id>.csv
    read_latent_file(path), LatentFolder(folder).latents(video_id), .header(video_id)
                                          the latent cache
    write_json(path, doc)                 a study's JSON result, atomically

Formats: docs/calibration.md ("Files"), core/manifest.h, models/latent_cache.h.
Scores, decisions and configuration values are never computed here: they are wmfc's, read from
its files (an experiment config's resolved values: `wmfc config show -c FILE [--key KEY]`).
Errors are DataError naming the file. Needs python3-yaml and python3-numpy (Debian).

As a command, for shell drivers (studies/ablation.sh), see USAGE.
"""
import csv
import json
import math
import os
import struct
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

# wmfc's CSV files are read by the product scripts' reader.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
import wmfc_plotting  # noqa: E402
from wmfc_plotting import DataError  # noqa: E402

# The newest format version of each file this module reads (the CSV files': wmfc_plotting's).
MANIFEST_VERSION = 1
PREDICTORS_VERSION = 1
LATENT_VERSION = 1
LATENT_MAGIC = b"WMFCLAT\n"
CLASSES = ("success", "failure", "ood")
SPLITS = ("train", "val", "calib", "test")
MANIFEST_KEYS = ("id", "path", "class", "split", "fps", "onset_s", "scenario", "severity", "site",
                 "station", "topic")
USAGE = """usage:
  wmfc_outputs.py split-manifest FOLDER SPLIT  writes FOLDER/manifest_SPLIT.yaml, the videos of
                                               one split of FOLDER/manifest.yaml
  wmfc_outputs.py as-test-manifest FOLDER      writes FOLDER/manifest_as_test.yaml, every video
                                               of FOLDER/manifest.yaml in the test split"""


# ---- eval's CSV files --------------------------------------------------------------------------

def read_csv(path, kind):
    """Rows of a wmfc CSV file as dicts of text; checks its `# wmfc <kind> format_version N`
    (the product scripts' reader, scripts/wmfc_plotting.py)."""
    return wmfc_plotting.read_wmfc_csv(path, kind)


def number(text):
    """A CSV number: '' is NaN (none), 'inf' is +inf."""
    return float("nan") if text == "" else float(text)


def read_per_video(path):
    """per_video.csv: one row per test video × metric × quantile (decisions, thresholds,
    trajectory scores, p-values; docs/calibration.md)."""
    return read_csv(path, "per_video")


def read_accuracy(path):
    """accuracy.csv: one row per quantile × metric."""
    return read_csv(path, "accuracy")


def read_frame_scores(path):
    """frame_scores.csv as {(metric, model): {id: (class, [(frame, score), ...])}}, the pairs in
    file order."""
    table = defaultdict(dict)
    for row in read_csv(path, "frame_scores"):
        videos = table[(row["metric"], row["model"])]
        entry = videos.setdefault(row["id"], (row["class"], []))
        entry[1].append((int(row["frame"]), float(row["score"])))
    if not table:
        raise DataError(f"{path}: no scores")
    return dict(table)


# ---- wmfc predictors ---------------------------------------------------------------------------

def read_predictors(path):
    """A `wmfc predictors` report (training/predictors.h): {model, split, ..., rows: [{data,
    videos, pairs, latent_ratio, floor, persistence, model}]}."""
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        raise DataError(f"{path}: cannot read the predictor report ({e})")
    if not isinstance(doc, dict) or doc.get("kind") != "wmfc-predictors":
        raise DataError(f"{path}: not a wmfc predictor report")
    if doc.get("format_version", 0) > PREDICTORS_VERSION:
        raise DataError(f"{path}: predictor report format version {doc['format_version']} is "
                        f"newer than this module reads ({PREDICTORS_VERSION})")
    return doc


# ---- manifests ---------------------------------------------------------------------------------

def _load_yaml(path, what):
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise DataError(f"{path}: cannot open file ({e.strerror})")
    try:
        # Every scalar as text, as yaml-cpp gives it to wmfc; numbers are converted where read.
        return yaml.load(text, Loader=yaml.BaseLoader)
    except yaml.YAMLError as e:
        raise DataError(f"{path}: malformed YAML in {what}: {e}")


def read_manifest(path):
    """The videos of a data-set manifest (core/manifest.h), in file order, as dicts with the
    manifest's keys: id, path (relative to the manifest's folder), class, split, fps and onset_s
    (floats), and scenario, severity, site and station where given. The top-level `regime` is not
    read: a manifest written from a subset of videos (write_manifest) declares none."""
    doc = _load_yaml(path, "a manifest")
    if not isinstance(doc, dict):
        raise DataError(f"{path}: a manifest must be a map with `videos:`")
    version = int(doc.get("format_version", "1"))
    if version > MANIFEST_VERSION:
        raise DataError(f"{path}: manifest format version {version} is newer than this module "
                        f"reads ({MANIFEST_VERSION})")
    entries = doc.get("videos")
    if not isinstance(entries, list) or not entries:
        raise DataError(f"{path}: the manifest lists no videos")
    videos, ids = [], set()
    for i, entry in enumerate(entries):
        where = f"{path}: videos[{i}]"
        if not isinstance(entry, dict):
            raise DataError(f"{where}: must be a map")
        unknown = sorted(set(entry) - set(MANIFEST_KEYS))
        if unknown:
            raise DataError(f"{where}.{unknown[0]}: unknown key")
        missing = [k for k in MANIFEST_KEYS[:6] if k not in entry]
        if missing:
            raise DataError(f"{where}: missing `{missing[0]}`")
        video = dict(entry)
        if video["class"] not in CLASSES:
            raise DataError(f"{where} ({video['id']}): unknown class '{video['class']}'")
        if video["split"] not in SPLITS:
            raise DataError(f"{where} ({video['id']}): unknown split '{video['split']}'")
        if video["id"] in ids:
            raise DataError(f"{where}: duplicate id '{video['id']}'")
        ids.add(video["id"])
        for key in ("fps", "onset_s", "severity"):
            if key in video:
                try:
                    video[key] = float(video[key])
                except (TypeError, ValueError):
                    raise DataError(f"{where}.{key}: must be a number, got '{video[key]}'")
        videos.append(video)
    return videos


def _atomic_write(path, text):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def write_manifest(path, videos):
    """Writes a manifest of `videos` (dicts as read_manifest gives them; paths relative to the
    folder of `path`) atomically, one flow map per video as `wmfc synth` writes them."""
    def plain(value):
        return int(value) if isinstance(value, float) and value.is_integer() else value

    entries = [{key: plain(video[key]) for key in MANIFEST_KEYS if key in video}
               for video in videos]
    text = yaml.safe_dump({"format_version": MANIFEST_VERSION, "videos": entries},
                          sort_keys=False, default_flow_style=None, allow_unicode=True,
                          width=math.inf)
    _atomic_write(path, text)


def write_json(path, doc):
    """Writes a study's result `doc` as indented JSON, atomically (a temporary file in the same
    folder, renamed when complete)."""
    _atomic_write(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")


def split_manifest(folder, split):
    """Writes FOLDER/manifest_<split>.yaml, the videos of one split of FOLDER/manifest.yaml (the
    same folder, so their paths stay as they are); returns its path."""
    folder = Path(folder)
    videos = [v for v in read_manifest(folder / "manifest.yaml") if v["split"] == split]
    if not videos:
        raise DataError(f"{folder / 'manifest.yaml'}: no {split} videos")
    out = folder / f"manifest_{split}.yaml"
    write_manifest(out, videos)
    return out


def as_test_manifest(folder):
    """Writes FOLDER/manifest_as_test.yaml, every video of FOLDER/manifest.yaml in the test split,
    so that `wmfc eval` scores them all (a study's features of another data set's videos);
    returns its path."""
    folder = Path(folder)
    videos = [dict(v, split="test") for v in read_manifest(folder / "manifest.yaml")]
    if not videos:
        raise DataError(f"{folder / 'manifest.yaml'}: no videos")
    out = folder / "manifest_as_test.yaml"
    write_manifest(out, videos)
    return out


# ---- the simulator's ground truth ---------------------------------------------------------------

def read_truth(path):
    """The rows of a truth/<id>.csv file (frame, t, dial_x, dial_y, dial_radius, …) as dicts of
    text."""
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        raise DataError(f"{path}: cannot open file ({e.strerror})")


# ---- the latent cache --------------------------------------------------------------------------

def _latent_header(path, data):
    if data[:8] != LATENT_MAGIC or len(data) < 12:
        raise DataError(f"{path}: not a wmfc latent file")
    (length,) = struct.unpack("<I", data[8:12])
    try:
        header = json.loads(data[12:12 + length])
    except ValueError as e:
        raise DataError(f"{path}: bad latent file header ({e})")
    if header.get("format_version", 0) > LATENT_VERSION:
        raise DataError(f"{path}: latent cache format version {header['format_version']} is "
                        f"newer than this module reads ({LATENT_VERSION})")
    return header, 12 + length


def read_latent_file(path):
    """A latent cache file (models/latent_cache.h: magic "WMFCLAT\\n", uint32 header length, JSON
    header, float32 or float16 payload) → (header, float32 array [T, C, h, w]). The payload's
    size and values are checked, not its hash."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise DataError(f"{path}: cannot open file ({e.strerror})")
    header, offset = _latent_header(path, data)
    try:
        dtype = {"float32": np.float32, "float16": np.float16}[header["key"]["dtype"]]
        shape = [int(s) for s in header["shape"]]
        payload_bytes = int(header["payload_bytes"])
    except (KeyError, TypeError, ValueError) as e:
        raise DataError(f"{path}: bad latent file header ({e!r})")
    if len(shape) != 4 or math.prod(shape) * np.dtype(dtype).itemsize != payload_bytes:
        raise DataError(f"{path}: header shape {shape} and payload size disagree")
    if len(data) - offset != payload_bytes:
        raise DataError(f"{path}: payload is {len(data) - offset} bytes, expected {payload_bytes}")
    latents = np.frombuffer(data, dtype=dtype, offset=offset).reshape(shape).astype(np.float32)
    if not np.isfinite(latents).all():
        raise DataError(f"{path}: latent values are NaN or Inf")
    return header, latents


class LatentFolder:
    """The latent files under a cache folder, by the video id of their headers. `latents(id)` and
    `header(id)` need exactly one file for the video: a folder with several (the cache of more
    than one tokenizer or frame key) is an error that says to point at one tokenizer's folder."""

    def __init__(self, folder):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise DataError(f"{folder}: not a latent cache folder")
        self.files = defaultdict(list)
        self.headers = {}
        for path in sorted(self.folder.rglob("*.latent")):
            with open(path, "rb") as f:
                start = f.read(12)
                length = struct.unpack("<I", start[8:12])[0] if len(start) == 12 else 0
                header, _ = _latent_header(path, start + f.read(length))
            self.files[header.get("video_id", path.stem)].append(path)
            self.headers[path] = header

    def _file(self, video_id):
        found = self.files.get(video_id, [])
        if len(found) != 1:
            raise DataError(f"{self.folder}: {len(found)} latent files for video {video_id} "
                            "(expected 1: point at one tokenizer's folder)")
        return found[0]

    def latents(self, video_id):
        """float64 [T, C, h, w]."""
        return read_latent_file(self._file(video_id))[1].astype(np.float64)

    def header(self, video_id):
        """The JSON header of the video's file (models/latent_cache.h): video_id, shape, and the
        key with the frames it holds, `skip` (latent frame i is video frame i·skip) and
        `trim_frames` (at most that many kept frames, the first; 0 = all)."""
        return self.headers[self._file(video_id)]


def main(argv):
    args = argv[1:]
    try:
        if len(args) == 3 and args[0] == "split-manifest":
            print(split_manifest(args[1], args[2]))
        elif len(args) == 2 and args[0] == "as-test-manifest":
            print(as_test_manifest(args[1]))
        else:
            sys.exit(USAGE)
    except DataError as e:
        sys.exit(f"wmfc_outputs: {e}")


if __name__ == "__main__":
    main(sys.argv)

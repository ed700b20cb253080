"""Files as wmfc writes them, for the tests of the studies: each writer follows the format of
its C++ writer (named below) on its own, without studies/wmfc_outputs.py, so the tests check
the studies' reader against the format rather than against itself."""
import json
import os
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ROOT / "studies"
PYTHON = "/usr/bin/python3"


def scenario_of(video_class):
    """A scenario of each class, as `wmfc synth` writes them."""
    return {"ood": "glare", "success": "success", "failure": "occlusion"}[video_class]


def write_manifest(folder, rows, fps=10, onset_s=2.5):
    """core/manifest.cpp save_manifest: `format_version`, then one flow map per video. rows:
    [(id, class, split)]; each video gets an (empty) file, as a manifest names existing files."""
    folder = Path(folder)
    (folder / "videos").mkdir(parents=True, exist_ok=True)
    lines = ["format_version: 1", "videos:"]
    for vid, video_class, split in rows:
        (folder / "videos" / f"{vid}.mp4").write_bytes(b"")
        lines.append(f"  - {{id: {vid}, path: videos/{vid}.mp4, class: {video_class}, "
                     f"split: {split}, fps: {fps}, onset_s: {onset_s}, "
                     f"scenario: {scenario_of(video_class)}}}")
    (folder / "manifest.yaml").write_text("\n".join(lines) + "\n")
    return folder / "manifest.yaml"


def fnv1a(data):
    """core/artifacts.cpp Hasher: 64-bit FNV-1a, 16 hex digits."""
    h = 0xcbf29ce484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def write_latent_file(path, video_id, latents, fp16=False, tokenizer="0123456789abcdef", skip=1):
    """models/latent_cache.cpp write_latent_file: magic, uint32 header length, JSON header, raw
    payload (float32, or float16 when the cache stores fp16); `skip`: the key's data.skip (latent
    frame i is video frame i·skip)."""
    payload = np.ascontiguousarray(latents, dtype=np.float16 if fp16 else np.float32).tobytes()
    t, _, h, w = latents.shape
    header = {"format_version": 1, "video_id": video_id,
              "key": {"tokenizer": tokenizer, "video": video_id, "width": 16 * w,
                      "height": 16 * h, "skip": skip, "trim_frames": t,
                      "dtype": "float16" if fp16 else "float32"},
              "shape": list(latents.shape), "payload_bytes": len(payload),
              "payload_hash": fnv1a(payload)}
    text = json.dumps(header).encode()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_bytes(b"WMFCLAT\n" + struct.pack("<I", len(text)) + text + payload)


def accuracy_csv(rows):
    """eval/table_model.cpp csv_text of the accuracy table (kind accuracy, version 2). rows:
    [(quantile, metric, ood_hits, failure_hits, success_hits, per_class_videos, undecided,
    videos)]; OOD (Succ) and OOD (Fail) as OOD (Total)."""
    header = ["quantile", "metric"]
    for key in ("ood_succ", "ood_fail", "ood_total", "fail_total", "succ_total"):
        header += [key, f"{key}_hits", f"{key}_videos"]
    header += ["undecided", "videos", "rule", "test"]
    lines = ["# wmfc accuracy format_version 2", ",".join(header)]
    for q, metric, ood, fail, succ, total, undecided, videos in rows:
        cells = [f"{q:g}", metric]
        for hits in (ood, ood, ood, fail, succ):
            cells += [f"{100.0 * hits / total:g}", str(hits), str(total)]
        cells += [str(undecided), str(videos), "empirical", "one_sided"]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def predictor_report(model, split, ratios):
    """training/predictors.cpp PredictorReport::to_json. ratios: {data class: the model's
    latent error over persistence's}."""
    rows = []
    for data, ratio in ratios.items():
        errors = {"floor": {"loss": 0.0, "rec": 0.0, "latent": 0.0},
                  "persistence": {"loss": 0.5, "rec": 0.02, "latent": 0.01},
                  "model": {"loss": 0.5, "rec": 0.02, "latent": 0.01 * ratio}}
        rows.append({"data": data, "videos": 4, "pairs": 40, "latent_ratio": ratio, **errors})
    return {"kind": "wmfc-predictors", "format_version": 1, "model": model, "split": split,
            "checkpoint": "best.pt", "architecture": "test", "loss": "test", "rows": rows}


class TempDir:
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="wmfc_studies_")
        self.tmp = Path(self._tmp.name)

    def tearDown(self):
        self._tmp.cleanup()


def no_torch_path(tmp):
    """A folder whose `torch` package fails to import: put first on PYTHONPATH, it makes any
    study that imports torch fail (no test may need python3-torch)."""
    folder = Path(tmp) / "no_torch"
    (folder / "torch").mkdir(parents=True, exist_ok=True)
    (folder / "torch" / "__init__.py").write_text(
        'raise ImportError("the studies must not need torch")\n')
    return folder


def run_study(tmp, script, *args, env=None, check=True):
    """Runs studies/<script> with Debian's python3 (torch unimportable); returns the process."""
    environment = dict(os.environ, **(env or {}))
    environment["PYTHONPATH"] = str(no_torch_path(tmp))
    environment["PYTHONDONTWRITEBYTECODE"] = "1"
    command = [PYTHON, str(STUDIES / script), *map(str, args)]
    process = subprocess.run(command, capture_output=True, text=True, env=environment,
                             cwd=ROOT)
    if check and process.returncode != 0:
        raise AssertionError(f"{' '.join(command)} failed ({process.returncode}):\n"
                             f"{process.stdout}\n{process.stderr}")
    return process


sys.path.insert(0, str(STUDIES))

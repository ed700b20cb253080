"""Shared readers for the wmfc scripts (per_video.csv, frame_scores.csv, accuracy.csv, bands.json).

Formats: docs/calibration.md. Only the Python standard library and matplotlib are used.
"""
import csv
import json
import math
import os
import tempfile

SUPPORTED_VERSIONS = {"per_video": 3, "frame_scores": 1, "accuracy": 2, "bands": 2}

LABELS = {
    "reconstruction_error": "Reconstruct. error",
    "latent_pred_error": "Latent pred. error",
    "latent_std": "Latent std dev.",
    "mahalanobis": "Mahalanobis",
    "pca_residual": "PCA residual (SPE)",
    "l2_to_mean": "Latent dist. (L2)",
    "cosine_to_mean": "Latent cosine dist.",
    "training_loss": "Training Loss",
    "frame_stats": "Frame stats (baseline)",
}
ORDER = list(LABELS)


class DataError(Exception):
    pass


def metric_label(key):
    return LABELS.get(key, key)


def metric_sort_key(key):
    return (ORDER.index(key) if key in ORDER else len(ORDER), key)


def read_wmfc_csv(path, kind):
    """Rows of a wmfc CSV as dicts; checks the leading '# wmfc <kind> format_version N' line."""
    try:
        with open(path, newline="") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise DataError(f"{path}: cannot open file ({e.strerror})")
    body = []
    for line in lines:
        if not body and line.startswith("#"):
            parts = line.split()
            if len(parts) >= 5 and parts[1] == "wmfc" and parts[3] == "format_version":
                if parts[2] != kind:
                    raise DataError(f"{path}: is a wmfc {parts[2]} file, expected {kind}")
                if int(parts[4]) > SUPPORTED_VERSIONS[kind]:
                    raise DataError(f"{path}: {kind} format version {parts[4]} is newer than "
                                    f"this script reads ({SUPPORTED_VERSIONS[kind]})")
            continue
        body.append(line)
    return list(csv.DictReader(body))


def number(text):
    """CSV number: '' is NaN, 'inf' is +inf."""
    return float("nan") if text == "" else float(text)


def read_bands(path):
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        raise DataError(f"{path}: cannot read bands ({e})")
    if doc.get("kind") != "wmfc-bands":
        raise DataError(f"{path}: not a wmfc bands file")
    if doc.get("format_version", 0) > SUPPORTED_VERSIONS["bands"]:
        raise DataError(f"{path}: bands format version {doc['format_version']} is newer than "
                        f"this script reads ({SUPPORTED_VERSIONS['bands']})")
    return doc


def robust_ceil(x):
    return math.ceil(x - 1e-9 * max(1.0, abs(x)))


def threshold(scores, q, method):
    """The order-statistic threshold of calibration/conformal.h (sorted scores)."""
    n = len(scores)
    k = robust_ceil((n + 1) * q) if method == "conformal" else max(1, robust_ceil(n * q))
    return math.inf if k > n else scores[k - 1]


def tail_level(q, test):
    """Level of each tail's order statistic: q one-sided, (1+q)/2 two-sided."""
    return q if test == "one_sided" else 0.5 * (1.0 + q)


def band_threshold(bands, model, metric, q):
    """The detectors' upper threshold of a band at level q (two-sided: its upper tail)."""
    band = bands["models"][model]["metrics"].get(metric)
    if band is None:
        return None
    return threshold(band["scores"], tail_level(q, band.get("test", "one_sided")), band["method"])


def same_quantile(a, b):
    return abs(a - b) <= 1e-9


def thresholds_from_rows(rows, metric, q):
    """(eta_success, eta_failure) of `metric` at level q from per_video rows, or None."""
    for r in rows:
        if r["metric"] == metric and same_quantile(number(r["quantile"]), q):
            return number(r["eta_success"]), number(r["eta_failure"])
    return None


def lower_thresholds_from_rows(rows, metric, q):
    """(eta_low_success, eta_low_failure) of a two-sided test from per_video rows, or None
    (one-sided, or a version-1 file)."""
    for r in rows:
        if r["metric"] == metric and same_quantile(number(r["quantile"]), q):
            if r.get("test", "one_sided") != "two_sided":
                return None
            return number(r["eta_low_success"]), number(r["eta_low_failure"])
    return None


def save_figure(fig, path):
    """Writes a PNG atomically: temporary file in the same folder, then rename."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".plot-", suffix=".png", dir=folder)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the PNG ordinary permissions
    try:
        fig.savefig(tmp, dpi=130, format="png")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise

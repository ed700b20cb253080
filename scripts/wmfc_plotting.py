"""Shared readers for the wmfc scripts (per_video.csv, frame_scores.csv, accuracy.csv, bands.json,
and the eval tables' JSON files).

Formats: docs/calibration.md. Only the Python standard library and matplotlib are used. The
scripts draw what wmfc wrote: thresholds from per_video.csv or bands.json (never recomputed from
the scores) and metric labels and order from an eval table's JSON file (accuracy.json).
"""
import csv
import json
import math
import os
import tempfile

MODELS = ("success", "failure")
SUPPORTED_VERSIONS = {"per_video": 3, "frame_scores": 1, "accuracy": 2, "bands": 6, "tables": 2}

class DataError(Exception):
    pass


def read_wmfc_csv(path, kind):
    """Rows of a wmfc CSV as dicts of text; checks its leading '# wmfc <kind> format_version N'
    line (every CSV file wmfc writes starts with one)."""
    try:
        with open(path, newline="") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise DataError(f"{path}: cannot open file ({e.strerror})")
    parts = lines[0].split() if lines else []
    if len(parts) < 5 or parts[0] != "#" or parts[1] != "wmfc" or parts[3] != "format_version":
        raise DataError(f"{path}: not a wmfc {kind} file (no `# wmfc {kind} format_version` line)")
    if parts[2] != kind:
        raise DataError(f"{path}: is a wmfc {parts[2]} file, expected {kind}")
    if int(parts[4]) > SUPPORTED_VERSIONS[kind]:
        raise DataError(f"{path}: {kind} format version {parts[4]} is newer than this script "
                        f"reads ({SUPPORTED_VERSIONS[kind]})")
    return list(csv.DictReader(line for line in lines[1:] if not line.startswith("#")))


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


def same_quantile(a, b):
    return abs(a - b) <= 1e-9


def levels_text(levels):
    return ", ".join(f"{q:g}" for q in sorted(levels)) or "none"


def read_labels(path):
    """Metric labels and their order as wmfc wrote them in an eval table's JSON file
    (accuracy.json, auroc.json, …: a `label` beside each row's `metric`)."""
    try:
        with open(path) as f:
            doc = json.load(f)
    except OSError as e:
        raise DataError(f"{path}: cannot read the metric labels ({e.strerror}); `wmfc eval` "
                        "writes them in its accuracy.json")
    except ValueError as e:
        raise DataError(f"{path}: cannot read the metric labels ({e})")
    if (not isinstance(doc, dict) or not str(doc.get("kind", "")).startswith("wmfc-") or
            ("rows" not in doc and "tables" not in doc)):
        raise DataError(f"{path}: not a wmfc table JSON file (accuracy.json, auroc.json, …)")
    if doc.get("format_version", 0) > SUPPORTED_VERSIONS["tables"]:
        raise DataError(f"{path}: table format version {doc['format_version']} is newer than "
                        f"this script reads ({SUPPORTED_VERSIONS['tables']})")
    rows = list(doc.get("rows", []))
    for table in doc.get("tables", []):
        rows += table.get("rows", [])
    labels = {}
    for r in rows:
        if "metric" not in r or "label" not in r:
            raise DataError(f"{path}: a row without 'metric' and 'label'")
        labels.setdefault(r["metric"], r["label"])
    if not labels:
        raise DataError(f"{path}: no rows, so no metric labels")
    return MetricLabels(path, labels)


class MetricLabels:
    """The labels of one table file, in its row order (wmfc's metric order)."""

    def __init__(self, path, labels):
        self.path = path
        self.labels = labels
        self.order = list(labels)

    def label(self, metric):
        if metric not in self.labels:
            raise DataError(f"{self.path}: no label for metric '{metric}' (it labels "
                            f"{', '.join(self.order)})")
        return self.labels[metric]

    def sorted(self, metrics):
        """`metrics` in the file's order; a metric it does not list is an error."""
        for m in metrics:
            self.label(m)
        return sorted(metrics, key=self.order.index)


def labels_path(per_video, labels=None):
    """--labels, or accuracy.json beside per_video.csv (where `wmfc eval` writes both)."""
    return labels or os.path.join(os.path.dirname(os.path.abspath(per_video)), "accuracy.json")


def rows_at(rows, metric, q):
    """The per_video rows of `metric` at level q (one per video)."""
    return [r for r in rows if r["metric"] == metric and same_quantile(number(r["quantile"]), q)]


def thresholds_from_rows(rows, metric, q):
    """(eta_success, eta_failure) of `metric` at level q from per_video rows, or None."""
    for r in rows_at(rows, metric, q):
        return number(r["eta_success"]), number(r["eta_failure"])
    return None


def lower_thresholds_from_rows(rows, metric, q):
    """(eta_low_success, eta_low_failure) of a two-sided test from per_video rows, or None
    (one-sided, or a version-1 file)."""
    for r in rows_at(rows, metric, q):
        if r.get("test", "one_sided") != "two_sided":
            return None
        return number(r["eta_low_success"]), number(r["eta_low_failure"])
    return None


def band_of(bands, path, model, metric):
    """A model's band of `metric` in bands.json; DataError naming the file when there is none."""
    band = bands["models"].get(model, {}).get("metrics", {}).get(metric)
    if band is None:
        raise DataError(f"{path}: no band for metric '{metric}' of the {model} model")
    return band


def recorded_threshold(bands, band, q):
    """The threshold entry bands.json records for `band` at level q under the band's own rule
    (`method`: its `k`, `eta` and, two-sided, `k_low`, `eta_low`), or None when q is not
    recorded."""
    recorded = [t for t in band.get("thresholds", []) if same_quantile(t["quantile"], q)]
    if not recorded:
        return None
    entry = recorded[0]
    if bands.get("format_version", 1) >= 2:  # one entry per rule; version 1: the band's rule only
        entry = entry[band["method"]]
    return entry


def band_thresholds(bands, path, model, metric, q):
    """(eta, eta_low) that bands.json records for a model's band at level q, by the band's own
    rule (`method`), or None when q is not recorded; eta_low is None for a one-sided band. null
    is ±inf (wmfc writes an infinite threshold so)."""
    band = band_of(bands, path, model, metric)
    entry = recorded_threshold(bands, band, q)
    if entry is None:
        return None
    eta = math.inf if entry["eta"] is None else float(entry["eta"])
    if band.get("test", "one_sided") != "two_sided":
        return eta, None
    low = entry["eta_low"]
    return eta, -math.inf if low is None else float(low)


def pair_thresholds(bands, path, model, metric, q, pairs):
    """Per pair t < `pairs`, the (eta, eta_low) of a band of `calibration.band_reference: pair`
    at level q: the order statistics, of the ranks k and k_low bands.json records for q under
    the band's rule, of the calibration videos' statistics of their first t+1 pairs (their
    value at t under the band statistic `last`, their running extremes otherwise; a trajectory
    that has ended counts with its whole). None for a band of the whole trajectory or a level
    bands.json does not record."""
    band = band_of(bands, path, model, metric)
    if band.get("reference", "trajectory") != "pair":
        return None
    entry = recorded_threshold(bands, band, q)
    if entry is None:
        return None
    trajectories = band.get("trajectories")
    if not trajectories or any(not t for t in trajectories):
        raise DataError(f"{path}: the per-pair band of '{metric}' ({model} model) has no "
                        "trajectories")
    last = band.get("statistic", "extremes") == "last"
    two_sided = band.get("test", "one_sided") == "two_sided"
    n = len(trajectories)
    out = []
    for t in range(pairs):
        if last:
            maxima = minima = [tr[min(t, len(tr) - 1)] for tr in trajectories]
        else:
            maxima = [max(tr[:min(t, len(tr) - 1) + 1]) for tr in trajectories]
            minima = [min(tr[:min(t, len(tr) - 1) + 1]) for tr in trajectories]
        k = entry["k"]
        eta = sorted(maxima)[k - 1] if k <= n else math.inf
        low = None
        if two_sided:
            k_low = entry["k_low"]
            low = sorted(minima)[n - k_low] if k_low <= n else -math.inf
        out.append((eta, low))
    return out


def decision_thresholds(rows, per_video, metric, q, bands=None, bands_path=None):
    """{model: (eta, eta_low)} of `metric` at level q as wmfc wrote them: the thresholds the
    videos were decided with (per_video.csv) when q was evaluated, else those bands.json records.
    eta_low is None for a one-sided test. DataError when neither file holds q."""
    etas = thresholds_from_rows(rows, metric, q)
    if etas is not None:
        lows = lower_thresholds_from_rows(rows, metric, q)
        return {m: (etas[i], lows[i] if lows else None) for i, m in enumerate(MODELS)}
    evaluated = {number(r["quantile"]) for r in rows if r["metric"] == metric}
    missing = (f"no threshold for '{metric}' at q={q:g}: {per_video} holds q = "
               f"{levels_text(evaluated)}")
    if bands is None:
        raise DataError(f"{missing}; pass --bands for the calibrated thresholds")
    out = {m: band_thresholds(bands, bands_path, m, metric, q) for m in MODELS}
    if None in out.values():
        raise DataError(f"{missing} and {bands_path} q = {levels_text(bands.get('quantiles', []))}"
                        " (the levels of calibration.quantiles and of `wmfc eval --quantile`)")
    return out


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

#!/usr/bin/python3
"""How separable are success, failure and OOD at all from what a detector sees?

A measuring stick for the detectors, never a detector: a classifier trained with the labels of
all three classes, OOD included, on the videos of other data sets of the same site (other video
seeds: every split, every class), and scored once on the test split of the main data set. Its
per-class accuracy is what the latents (and, with --frame-scores, wmfc's per-pair scores) allow
when the classes' labels are known; a detector that sees no OOD video in training is not
expected to do better. It is an estimate from two classifiers on these features, not a bound.

    studies/ceiling.py --train DATA_DIR:CACHE_DIR [--train ...] --test DATA_DIR:CACHE_DIR
        [--frame-scores DATA_DIR:FRAME_SCORES ...] [--last-seconds 2] [--out ceiling.json]

Features per video, from its last `--last-seconds` (latent frame i is video frame i·skip, skip
from the file's header; a frame is in the last S seconds when the last kept frame is less than
S·fps video frames after it, fps from the manifest):
  - the mean and the standard deviation over those frames of each latent value [C·h·w], each
    block reduced by its own PCA (`--pca-dims` components), fitted on the training videos only
    (inside every cross-validation fold);
  - with --frame-scores, for every (metric, model) of the test set's frame_scores.csv, the mean
    of the pair scores that end in those seconds.
Model: standardised logistic regression or a random forest (both with balanced class weights),
whichever has the higher mean balanced accuracy (the mean of the per-class accuracies) in a
seeded stratified k-fold cross-validation on the training videos (ties: the linear model); it
is refitted on all training videos and scored once on the test videos. The test split is used
for nothing else; a --train entry that is the test data set, or that holds one of its videos'
files, is refused.

Output: the cross-validation scores and the test accuracy per class (%) as Markdown on stdout,
diagnostics on stderr, and --out (JSON, kind wmfc-ceiling, written atomically). Reads wmfc's
files through studies/wmfc_outputs.py; Debian's python3, numpy, scikit-learn and yaml.
"""
import argparse
import os
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from sklearn.compose import ColumnTransformer
from sklearn.decomposition import PCA
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from wmfc_outputs import (CLASSES, DataError, LatentFolder, read_frame_scores, read_manifest,
                          write_json)

FORMAT_VERSION = 1
# The accuracy columns as wmfc's accuracy table names them (eval/tables.cpp).
COLUMNS = (("ood", "ood_total", "OOD (Total)"), ("failure", "fail_total", "Fail (Total)"),
           ("success", "succ_total", "Succ (Total)"))
LINEAR, NONLINEAR = "logistic_regression", "random_forest"


def fail(message):
    sys.exit(f"ceiling: {message}")


def in_last_seconds(frames, last_frame, fps, seconds):
    """Mask of the video frames `frames` (numbers, as wmfc counts them) that lie in the last
    `seconds` of a video whose last kept frame is `last_frame`: less than seconds·fps frames
    before it (with skip s and fps f, the last ⌈seconds·f/s⌉ kept frames)."""
    return (last_frame - np.asarray(frames)) < seconds * fps - 1e-9


def split_spec(text, option, second):
    parts = text.split(":")
    if len(parts) != 2 or not all(parts):
        fail(f"{option} {text}: expected DATA_DIR:{second}")
    return Path(parts[0]), Path(parts[1])


class DataSet:
    """One data set's videos (all, or one split), their latent cache and, optionally, their
    frame_scores.csv."""

    def __init__(self, data_dir, cache_dir, split=None):
        self.data_dir = data_dir
        self.manifest = data_dir / "manifest.yaml"
        videos = read_manifest(self.manifest)
        self.videos = [v for v in videos if split is None or v["split"] == split]
        if not self.videos:
            raise DataError(f"{self.manifest}: no {split} videos")
        counts = Counter(v["class"] for v in self.videos)
        empty = [c for c in CLASSES if counts[c] == 0]
        if empty:
            what = f"{split} split" if split else "videos"
            raise DataError(f"{self.manifest}: no {empty[0]} videos among its {what} (the "
                            "ceiling needs all three classes)")
        self.counts = {c: counts[c] for c in CLASSES}
        self.cache = LatentFolder(cache_dir)
        self.scores_file = None
        self.scores = None

    def same_folder(self, other):
        return os.path.realpath(self.data_dir) == os.path.realpath(other.data_dir)

    def video_files(self):
        """{real path of the video's file: id}."""
        return {os.path.realpath(self.data_dir / v["path"]): v["id"] for v in self.videos}

    def features(self, video, seconds, score_keys):
        """(latent mean, latent std, frame-score means) of the video's last `seconds`."""
        vid = video["id"]
        z = self.cache.latents(vid)
        skip = int(self.cache.header(vid)["key"]["skip"])
        if z.shape[0] < 2:
            raise DataError(f"{self.cache.folder}: video {vid} has {z.shape[0]} latent frame(s), "
                            "expected at least 2")
        frames = np.arange(z.shape[0]) * skip
        window = z[in_last_seconds(frames, frames[-1], video["fps"], seconds)]
        flat = window.reshape(len(window), -1)
        means = []
        for metric, model in score_keys:
            entry = self.scores[(metric, model)].get(vid)
            if entry is None:
                raise DataError(f"{self.scores_file}: no {metric} scores of the {model} model for "
                                f"video {vid} ({self.manifest})")
            video_class, pairs = entry
            if video_class != video["class"]:
                raise DataError(f"{self.scores_file}: video {vid} is {video_class}, "
                                f"{self.manifest} says {video['class']}")
            pair_frames = np.array([f for f, _ in pairs])
            if pair_frames.max() != frames[-1]:
                raise DataError(f"{self.scores_file}: the pairs of video {vid} end at frame "
                                f"{pair_frames.max()}, its latents in {self.cache.folder} at "
                                f"frame {frames[-1]} (scored with another data.skip or "
                                "data.trim_frames?)")
            scores = np.array([s for _, s in pairs])
            mean = scores[in_last_seconds(pair_frames, frames[-1], video["fps"], seconds)].mean()
            if not np.isfinite(mean):
                raise DataError(f"{self.scores_file}: video {vid}'s {metric} scores of the "
                                f"{model} model in its last {seconds:g} s are not finite")
            means.append(mean)
        return flat.mean(axis=0), flat.std(axis=0), np.array(means)


def feature_matrix(data_sets, seconds, score_keys):
    """X [videos, 2·D + K] (latent means, latent stds, frame-score means), labels, D."""
    rows, labels, shape = [], [], None
    for data in data_sets:
        for video in data.videos:
            mean, std, scores = data.features(video, seconds, score_keys)
            if shape is None:
                shape, first = mean.shape, data.cache.folder
            elif mean.shape != shape:
                raise DataError(f"{data.cache.folder}: video {video['id']} has {mean.size} latent "
                                f"values a frame, {first} {shape[0]} (another tokenizer or "
                                "resolution)")
            rows.append(np.concatenate([mean, std, scores]))
            labels.append(video["class"])
    return np.array(rows), np.array(labels), shape[0]


def candidates(latent_dims, pca_dims, score_count, trees, seed):
    """The linear and the non-linear classifier, each behind the same features: a PCA of the
    latent means and one of the latent stds, the frame-score means as they are."""
    def features():
        blocks = [("latent_mean", PCA(pca_dims, random_state=seed), slice(0, latent_dims)),
                  ("latent_std", PCA(pca_dims, random_state=seed),
                   slice(latent_dims, 2 * latent_dims))]
        if score_count:
            blocks.append(("frame_scores", "passthrough",
                           slice(2 * latent_dims, 2 * latent_dims + score_count)))
        return ColumnTransformer(blocks)

    return {
        LINEAR: Pipeline([("features", features()), ("scale", StandardScaler()),
                          ("model", LogisticRegression(max_iter=10000,
                                                       class_weight="balanced"))]),
        NONLINEAR: Pipeline([("features", features()),
                             ("model", RandomForestClassifier(n_estimators=trees,
                                                              class_weight="balanced",
                                                              random_state=seed))]),
    }


def parse_args(argv):
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--train", action="append", required=True, metavar="DATA_DIR:CACHE_DIR",
                        help="a training data set (all its videos): its folder with "
                             "manifest.yaml and its latent cache folder (one tokenizer's); "
                             "repeatable")
    parser.add_argument("--test", required=True, metavar="DATA_DIR:CACHE_DIR",
                        help="the main data set, whose test split is scored")
    parser.add_argument("--frame-scores", action="append", default=[],
                        metavar="DATA_DIR:FRAME_SCORES",
                        help="a data set's frame_scores.csv (wmfc eval); given for one, needed "
                             "for every --train and the --test data set")
    parser.add_argument("--last-seconds", type=float, default=2.0,
                        help="the features are of the video's last seconds")
    parser.add_argument("--pca-dims", type=int, default=16,
                        help="PCA components of the latent means and of the latent stds each "
                             "(at most the smallest number of videos a fold trains on)")
    parser.add_argument("--folds", type=int, default=5,
                        help="stratified cross-validation folds on the training videos (at most "
                             "the smallest class's count)")
    parser.add_argument("--trees", type=int, default=500, help="trees of the random forest")
    parser.add_argument("--seed", type=int, default=0, help="folds and random forest")
    parser.add_argument("--out", type=Path, default=Path("ceiling.json"), help="the JSON result")
    args = parser.parse_args(argv)
    if not args.last_seconds > 0:
        parser.error(f"--last-seconds: must be > 0, got {args.last_seconds:g}")
    if args.pca_dims < 1:
        parser.error(f"--pca-dims: must be >= 1, got {args.pca_dims}")
    if args.trees < 1:
        parser.error(f"--trees: must be >= 1, got {args.trees}")
    if args.folds < 2:
        parser.error(f"--folds: must be >= 2, got {args.folds}")
    return args


def load(args):
    """The training data sets and the test split, their frame_scores attached; refuses any
    training data that is the test data."""
    test = DataSet(*split_spec(args.test, "--test", "CACHE_DIR"), split="test")
    train = [DataSet(*split_spec(spec, "--train", "CACHE_DIR")) for spec in args.train]
    test_files = test.video_files()
    seen = {}
    for data in train:
        if data.same_folder(test):
            raise DataError(f"--train {data.data_dir}: is the --test data set; its test split "
                            "must never be trained on")
        for path, vid in data.video_files().items():
            if path in test_files:
                raise DataError(f"--train {data.data_dir}: video {vid} ({path}) is test video "
                                f"{test_files[path]} of --test {test.data_dir}")
            if path in seen:
                raise DataError(f"--train {data.data_dir}: video {vid} ({path}) is also in "
                                f"--train {seen[path]}")
            seen[path] = data.data_dir
    score_keys = []
    if args.frame_scores:
        files = {}
        for spec in args.frame_scores:
            folder, file = split_spec(spec, "--frame-scores", "FRAME_SCORES")
            files[os.path.realpath(folder)] = file
        for data in (test, *train):
            file = files.pop(os.path.realpath(data.data_dir), None)
            if file is None:
                raise DataError(f"--frame-scores: none given for {data.data_dir} (needed for "
                                "every --train and the --test data set)")
            data.scores_file, data.scores = file, read_frame_scores(file)
        if files:
            raise DataError(f"--frame-scores {next(iter(files))}: not a --train or --test data "
                            "set")
        score_keys = sorted(test.scores)
        for data in train:
            missing = [key for key in score_keys if key not in data.scores]
            if missing:
                raise DataError(f"{data.scores_file}: no {missing[0][0]} scores of the "
                                f"{missing[0][1]} model ({test.scores_file} has them)")
    return train, test, score_keys


def per_class_accuracy(truth, predicted):
    """{class: % of its videos classified as it}."""
    return {c: 100.0 * float(np.mean(predicted[truth == c] == c)) for c in CLASSES}


def main(argv):
    args = parse_args(argv)
    try:
        train, test, score_keys = load(args)
        x_train, y_train, latent_dims = feature_matrix(train, args.last_seconds, score_keys)
        x_test, y_test, test_dims = feature_matrix([test], args.last_seconds, score_keys)
    except DataError as e:
        fail(str(e))
    if test_dims != latent_dims:
        fail(f"{test.cache.folder}: {test_dims} latent values a frame, the training caches "
             f"{latent_dims} (another tokenizer or resolution)")
    train_counts = Counter(y_train)
    folds = min(args.folds, min(train_counts.values()))
    if folds < 2:
        fail(f"--train: {min(train_counts, key=train_counts.get)} has "
             f"{min(train_counts.values())} training video; cross-validation needs 2 or more")
    splits = list(StratifiedKFold(folds, shuffle=True, random_state=args.seed)
                  .split(x_train, y_train))
    pca_dims = min(args.pca_dims, latent_dims, min(len(fit) for fit, _ in splits))
    print(f"ceiling: {len(y_train)} training videos ({len(train)} data sets), {len(y_test)} test "
          f"videos; last {args.last_seconds:g} s; latent {latent_dims} values → PCA {pca_dims} "
          f"(mean) + {pca_dims} (std); {len(score_keys)} frame-score means; {folds} folds",
          file=sys.stderr)

    models = candidates(latent_dims, pca_dims, len(score_keys), args.trees, args.seed)
    cv = {name: 100.0 * float(np.mean(cross_val_score(model, x_train, y_train, cv=splits,
                                                      scoring="balanced_accuracy")))
          for name, model in models.items()}
    chosen = NONLINEAR if cv[NONLINEAR] > cv[LINEAR] else LINEAR
    predicted = models[chosen].fit(x_train, y_train).predict(x_test)
    accuracy = per_class_accuracy(y_test, predicted)
    mean = float(np.mean(list(accuracy.values())))

    print(f"### Separability ceiling: the last {args.last_seconds:g} s of each video\n")
    print(f"Cross-validation on the {len(y_train)} training videos ({folds} folds, balanced "
          "accuracy, %):\n")
    print("| Model | CV score |")
    print("| --- | ---: |")
    for name, score in cv.items():
        print(f"| {name}{' (chosen)' if name == chosen else ''} | {score:.2f} |")
    print(f"\nAccuracy (%) of {chosen} on the {len(y_test)} test videos of {test.data_dir}:\n")
    print("| Model | " + " | ".join(label for _, _, label in COLUMNS) + " | Mean |")
    print("| --- |" + " ---: |" * (len(COLUMNS) + 1))
    print(f"| {chosen} | " + " | ".join(f"{accuracy[c]:.2f}" for c, _, _ in COLUMNS) +
          f" | {mean:.2f} |")

    doc = {"format_version": FORMAT_VERSION, "kind": "wmfc-ceiling",
           **{key: accuracy[c] for c, key, _ in COLUMNS}, "mean": mean,
           "model": chosen, "cv_score": cv[chosen], "cv_scores": cv, "folds": folds,
           "seed": args.seed,
           "train_videos": {c: int(train_counts[c]) for c in CLASSES},
           "test_videos": dict(test.counts),
           "features": {"last_seconds": args.last_seconds, "latent_values": latent_dims,
                        "pca_dims": pca_dims,
                        "frame_scores": [f"{metric}/{model}" for metric, model in score_keys]},
           "train_data": [str(d.data_dir) for d in train], "test_data": str(test.data_dir)}
    try:
        write_json(args.out, doc)
    except OSError as e:
        fail(f"{args.out}: cannot write ({e.strerror})")
    print(f"ceiling: wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])

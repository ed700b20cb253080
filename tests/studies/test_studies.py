"""The studies (studies/README.md) on files written as wmfc writes them (fixtures.py), with
Debian's python3 and no torch. Run: /usr/bin/python3 -m unittest discover -s tests/studies -v.
With WMFC_BINARY (ctest sets it), the pooled manifests are also checked by `wmfc manifest check`,
and the ablation variants and driver, which take configuration values from `wmfc config show`,
are tested (skipped without it)."""
import json
import os
import re
import subprocess
import unittest
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from fixtures import (ROOT, STUDIES, TempDir, accuracy_csv, no_torch_path, predictor_report,
                      run_study, write_latent_file, write_manifest)

WMFC = os.environ.get("WMFC_BINARY", "")
NEEDS_WMFC = "needs WMFC_BINARY (ctest sets it): configuration values come from `wmfc config show`"


def config_show(config, sets=(), key=None):
    """`wmfc config show` of an experiment config, run in the repository (paths relative to it):
    the resolved configuration as YAML text, or one key's value."""
    command = [WMFC, "config", "show", "-c", str(config)]
    for name, value in sets:
        command += ["--set", f"{name}={value}"]
    if key:
        command += ["--key", key]
    process = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    if process.returncode != 0:
        raise AssertionError(f"{' '.join(command)} failed ({process.returncode}):\n"
                             f"{process.stderr}")
    return process.stdout


def pooled_videos(manifest):
    """{id: (split, path)} of a manifest, read with plain YAML (not the studies' reader)."""
    doc = yaml.safe_load(Path(manifest).read_text())
    return {v["id"]: (v["split"], Path(manifest).parent / v["path"]) for v in doc["videos"]}


class PoolTrainingVideos(TempDir, unittest.TestCase):
    def pool(self, *folders):
        run_study(self.tmp, "pool_training_videos.py", *folders, self.tmp / "pooled")
        manifest = self.tmp / "pooled" / "manifest.yaml"
        if WMFC:
            check = subprocess.run([WMFC, "manifest", "check", "--no-probe", str(manifest)],
                                   capture_output=True, text=True)
            self.assertEqual(check.returncode, 0, check.stderr)
            self.assertIn(f"{len(pooled_videos(manifest))} videos, valid", check.stdout)
        return pooled_videos(manifest)

    def test_keeps_the_data_and_moves_the_selections_other_splits_to_train(self):
        write_manifest(self.tmp / "paper", [("v000", "success", "train"),
                                            ("v001", "failure", "calib"),
                                            ("v002", "ood", "test")])
        write_manifest(self.tmp / "select", [("v000", "success", "val"),
                                             ("v001", "failure", "calib"),
                                             ("v002", "ood", "test"),
                                             ("v003", "failure", "train")])
        by_id = self.pool(self.tmp / "paper", self.tmp / "select")
        pooled = self.tmp / "pooled"
        self.assertEqual(by_id, {
            "v000": ("train", pooled / "data/videos/v000.mp4"),
            "v001": ("calib", pooled / "data/videos/v001.mp4"),
            "v002": ("test", pooled / "data/videos/v002.mp4"),
            "select_v000": ("train", pooled / "selection/videos/v000.mp4"),
            "select_v001": ("train", pooled / "selection/videos/v001.mp4"),
            "select_v003": ("train", pooled / "selection/videos/v003.mp4")})
        # Through the links, the same files as the two data sets'; the selection's test video
        # stays out.
        for vid, (_, path) in by_id.items():
            source = "select" if vid.startswith("select_") else "paper"
            self.assertTrue(os.path.samefile(
                path, self.tmp / source / "videos" / f"{vid[vid.index('v'):]}.mp4"), vid)

    def test_takes_further_data_sets_through_links_of_their_own(self):
        write_manifest(self.tmp / "paper", [("v000", "success", "train")])
        write_manifest(self.tmp / "select", [("v000", "failure", "calib"),
                                             ("v001", "ood", "test")])
        write_manifest(self.tmp / "more", [("v000", "success", "val"),
                                           ("v001", "failure", "test")])
        pooled = self.tmp / "pooled"
        self.assertEqual(self.pool(self.tmp / "paper", self.tmp / "select", self.tmp / "more"), {
            "v000": ("train", pooled / "data/videos/v000.mp4"),
            "select_v000": ("train", pooled / "selection/videos/v000.mp4"),
            "more_v000": ("train", pooled / "selection2/videos/v000.mp4")})
        self.assertTrue(os.path.samefile(pooled / "selection2/videos/v000.mp4",
                                         self.tmp / "more/videos/v000.mp4"))

    def test_keeps_every_field_of_a_video(self):
        write_manifest(self.tmp / "paper", [("v000", "success", "train")], fps=12.5, onset_s=3)
        write_manifest(self.tmp / "select", [("v000", "failure", "val")])
        run_study(self.tmp, "pool_training_videos.py", self.tmp / "paper", self.tmp / "select",
                  self.tmp / "pooled")
        doc = yaml.safe_load((self.tmp / "pooled" / "manifest.yaml").read_text())
        self.assertEqual(doc["format_version"], 1)
        self.assertEqual(doc["videos"], [
            {"id": "v000", "path": "data/videos/v000.mp4", "class": "success", "split": "train",
             "fps": 12.5, "onset_s": 3, "scenario": "success"},
            {"id": "select_v000", "path": "selection/videos/v000.mp4", "class": "failure",
             "split": "train", "fps": 10, "onset_s": 2.5, "scenario": "occlusion"}])


class CoverageCeiling(TempDir, unittest.TestCase):
    def test_matches_the_symmetry_and_a_simulation(self):
        # With as many test as calibration trajectories, "at least k of the test scores are <=
        # the k-th calibration score" has probability 1/2 by symmetry between the two samples.
        # For 20 calibration and 40 test trajectories, 10^5 simulated draws (uniform scores,
        # seed 2) give 0.432.
        table = run_study(self.tmp, "coverage_ceiling.py", "success:45:45", "failure:37:37",
                          "other:20:40", "--quantiles", "0.9").stdout
        self.assertIn("| success | 45 | 45 | 0.90 | 41 | 0.891 | 0.500 |", table)
        self.assertIn("| failure | 37 | 37 | 0.90 | 34 | 0.895 | 0.500 |", table)
        self.assertIn("| other | 20 | 40 | 0.90 | 18 | 0.857 | 0.429 |", table)


def write_score_files(folder):
    """A frame_scores.csv of latent_pred_error for both models and the ground truth
    analyze_scores.py reads (frame, time t and the dial's position), 20 frames at 10 fps:
    second 0 holds the pairs ending on frames 1-9, second 1 those ending on frames 10-19."""
    (folder / "truth").mkdir(parents=True)
    lines = ["# wmfc frame_scores format_version 1", "id,class,metric,model,pair,frame,time_s,score"]
    for v in range(6):
        ood = v >= 3
        vid = f"v00{v}"
        truth = ["frame,t,dial_x,dial_y,dial_radius"]
        truth += [f"{f},{f / 10.0:g},{100 + f},50,20" for f in range(20)]
        (folder / "truth" / f"{vid}.csv").write_text("\n".join(truth) + "\n")
        for model in ("success", "failure"):
            for frame in range(1, 20):
                # The OOD videos score higher in the first second and lower in the second.
                base = (2.0 if ood else 1.0) if frame < 10 else (0.5 if ood else 1.0)
                lines.append(f"{vid},{'ood' if ood else 'success'},latent_pred_error,{model},"
                             f"{frame - 1},{frame},{frame / 10.0:g},"
                             f"{base + 0.01 * v + 0.001 * frame:g}")
    (folder / "frame_scores.csv").write_text("\n".join(lines) + "\n")


class AnalyzeScores(TempDir, unittest.TestCase):
    def test_gives_the_minimum_and_each_seconds_auroc_in_their_direction(self):
        write_score_files(self.tmp)
        text = run_study(self.tmp, "analyze_scores.py", "--frame-scores",
                         self.tmp / "frame_scores.csv", "--truth", self.tmp / "truth",
                         "--by-second", "latent_pred_error").stdout
        # Aggregations max, q90, mean, median, min: the OOD videos' maxima are all higher, their
        # medians (9 high pairs, 10 low) and minima all lower.
        self.assertIn("| latent_pred_error | success: success vs ood | 1.000 | 1.000 | 1.000 | "
                      "0.000 | 0.000 |", text)
        # By second: OOD above success in the first, below in the second; no failure videos, so
        # the contrasts that need them have no AUROC.
        self.assertIn("| latent_pred_error | success: success vs ood | 1.00 | 0.00 |", text)
        self.assertIn("| latent_pred_error | success: success vs failure | – | – |", text)

    def test_gives_the_median_score_of_each_second_around_the_onset(self):
        # Onsets at 1.0 s (v000-v002) and 0.5 s (v003-v005). The success videos score about 1
        # throughout; the OOD videos 2 before frame 10 and 0.5 from it, so their second −1
        # (frames 0-4 before the onset at 0.5 s, pairs ending on 1-4), second 0 (frames 5-14)
        # and second 1 (15-19) hold 2 / a mix / 0.5 (plus 0.01·v + 0.001·frame; medians).
        write_score_files(self.tmp)
        lines = ["# wmfc per_video format_version 3", "id,class,scenario,fps,onset_s,metric"]
        for v in range(6):
            cls = "ood" if v >= 3 else "success"
            lines.append(f"v00{v},{cls},{'glare' if v >= 3 else 'success'},10,"
                         f"{0.5 if v >= 3 else 1.0},latent_pred_error")
        (self.tmp / "per_video.csv").write_text("\n".join(lines) + "\n")
        text = run_study(self.tmp, "analyze_scores.py", "--frame-scores",
                         self.tmp / "frame_scores.csv", "--truth", self.tmp / "truth",
                         "--per-video", self.tmp / "per_video.csv",
                         "--around-onset", "latent_pred_error").stdout
        table = text.split("## Pair scores around the onset")[1].splitlines()
        row = next(line for line in table
                   if line.startswith("| latent_pred_error | success | ood |"))
        cells = [c.strip() for c in row.strip("|").split("|")][3:]
        self.assertEqual(cells[:4], ["–", "–", "–", "–"])  # −5 … −2 s: no pairs
        self.assertEqual(cells[4], "2.04 (3)")   # −1 s: pairs 1-4, 2 + 0.01·v + 0.001·frame
        self.assertEqual(cells[5], "1.30 (3)")   # 0 s: frames 5-9 at 2, 10-14 at 0.5
        self.assertEqual(cells[6], "0.56 (3)")   # +1 s: frames 15-19
        self.assertEqual(cells[7:], ["–"] * 4)
        success = next(line for line in table
                       if line.startswith("| latent_pred_error | success | success |"))
        self.assertIn("| 1.01 (3) | 1.02 (3) |", success)  # −1 s (frames 1-9), 0 s (10-19)

    def test_around_onset_needs_the_per_video_file(self):
        write_score_files(self.tmp)
        process = run_study(self.tmp, "analyze_scores.py", "--frame-scores",
                            self.tmp / "frame_scores.csv", "--truth", self.tmp / "truth",
                            "--around-onset", "latent_pred_error", check=False)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("--around-onset needs --per-video (each video's onset and fps)",
                      process.stderr)

    def test_names_a_truth_file_without_times(self):
        write_score_files(self.tmp)
        (self.tmp / "truth" / "v000.csv").write_text(
            "frame,dial_x,dial_y,dial_radius\n0,1,1,20\n1,2,1,20\n")
        process = run_study(self.tmp, "analyze_scores.py", "--frame-scores",
                            self.tmp / "frame_scores.csv", "--truth", self.tmp / "truth",
                            "--by-second", "latent_pred_error", check=False)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn(f"{self.tmp / 'truth' / 'v000.csv'}: needs a time column t and two frames",
                      process.stderr)

    def test_divides_by_the_persistence_error_of_the_cached_latents(self):
        # Two success and two OOD videos of 3 frames whose latents change by 1 per frame
        # (persistence error 1) for success and by 2 (error 4) for OOD; the model's errors are 2
        # on every pair of every video, so only the ratio orders the classes (OOD lower).
        lines = ["# wmfc frame_scores format_version 1",
                 "id,class,metric,model,pair,frame,time_s,score"]
        (self.tmp / "truth").mkdir()
        for v, cls in enumerate(("success", "success", "ood", "ood")):
            step = 1.0 if cls == "success" else 2.0
            z = np.stack([np.full((2, 1, 2), step * t + 0.01 * v) for t in range(3)])
            write_latent_file(self.tmp / "cache" / "tok" / f"v{v}.latent", f"v{v}", z)
            (self.tmp / "truth" / f"v{v}.csv").write_text(
                "frame,t,dial_x,dial_y,dial_radius\n" +
                "".join(f"{t},{t / 10:g},{100 + t},50,20\n" for t in range(3)))
            lines += [f"v{v},{cls},latent_pred_error,success,{t - 1},{t},{t / 10:g},2"
                      for t in (1, 2)]
        (self.tmp / "frame_scores.csv").write_text("\n".join(lines) + "\n")
        text = run_study(self.tmp, "analyze_scores.py", "--frame-scores",
                         self.tmp / "frame_scores.csv", "--truth", self.tmp / "truth",
                         "--latent-cache", self.tmp / "cache").stdout
        self.assertIn("| success: success vs ood | 0.000 (0.500) | 0.000 (0.500) | "
                      "0.000 (0.500) | 0.000 (0.500) | 0.000 (0.500) |", text)


def write_variant(run, confirm_ood_hits):
    """A variant folder of studies/ablation.sh: both models' latent predictor reports on the
    calibration pairs, their training times, and a one-sided accuracy table on each classified
    set (the latent prediction error and the frame-statistics baseline at q = 0.90)."""
    for model, own, other in (("success", 0.7, 0.8), ("failure", 1.0, 2.5)):
        ratios = {model: own, "failure" if model == "success" else "success": other}
        (run / model).mkdir(parents=True)
        (run / model / "predictors_latent_calib.json").write_text(
            json.dumps(predictor_report(model, "calib", ratios), indent=2))
        (run / model / "train_seconds.txt").write_text("100\n")
    for on, ood_hits in (("select", 5), ("confirm", confirm_ood_hits)):
        (run / "one_sided" / on).mkdir(parents=True)
        (run / "one_sided" / on / "accuracy.csv").write_text(accuracy_csv([
            (0.9, "latent_pred_error", ood_hits, 6, 7, 10, 3, 30),
            (0.9, "frame_stats", 8, 6, 2, 10, 3, 30)]))


class AblationTable(TempDir, unittest.TestCase):
    def table(self, *on):
        return run_study(self.tmp, "ablation_table.py", *on, self.tmp / "runs", "v").stdout

    def test_reads_the_set_it_is_asked_for(self):
        write_variant(self.tmp / "runs" / "v", 9)
        # Success model 0.7 / 0.8 of persistence, failure model 1.0 / 2.5; latent prediction
        # error 50 / 60 / 70 % (mean 60) on the selection set, frame statistics 80 / 60 / 20
        # (mean 53.3).
        select = self.table()
        self.assertIn("| v | 0.700 / 0.800 | 1.000 / 2.500 | 200 | one-sided | "
                      "50.0 / 60.0 / 70.0 | 3/30 | latent_pred_error (60.0) | 53.3 |", select)
        self.assertEqual(self.table("--on", "select"), select)
        # On the confirmation set the latent prediction error's OOD is 90 %: mean 73.3.
        self.assertIn("| v | 0.700 / 0.800 | 1.000 / 2.500 | 200 | one-sided | "
                      "90.0 / 60.0 / 70.0 | 3/30 | latent_pred_error (73.3) | 53.3 |",
                      self.table("--on", "confirm"))

    def test_refuses_a_table_of_a_newer_format(self):
        write_variant(self.tmp / "runs" / "v", 9)
        path = self.tmp / "runs" / "v" / "one_sided" / "select" / "accuracy.csv"
        path.write_text(path.read_text().replace("format_version 2", "format_version 3"))
        process = run_study(self.tmp, "ablation_table.py", self.tmp / "runs", "v", check=False)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn(f"{path}: accuracy format version 3 is newer", process.stderr)


def write_moving_dial(root, vid, drift):
    """A latent video whose every frame is the same linear pattern in the dial's own coordinates,
    ((x, y) − dial centre) / dial radius, sampled at the centres of a 16 × 9 grid over a
    640 × 360 frame, plus `drift` × frame: the dial moves by (30, −10) px and grows by 10 % a
    frame. Bilinear resampling reproduces a linear pattern exactly, so the camera's motion
    explains every change but the drift."""
    frames, rows, cols = 4, 9, 16
    z = np.zeros((frames, 2, rows, cols))
    truth = ["frame,t,dial_x,dial_y,dial_radius"]
    for t in range(frames):
        cx, cy, r = 200 + 30 * t, 180 - 10 * t, 40 * 1.1 ** t
        truth.append(f"{t},{t / 10:g},{cx},{cy},{r!r}")
        u = ((np.arange(cols) + 0.5) * 40 - cx)[None, :] / r
        v = ((np.arange(rows) + 0.5) * 40 - cy)[:, None] / r
        z[t, 0] = u + 0.5 * v + drift * t
        z[t, 1] = -0.3 * u + v
    (root / "truth" / f"{vid}.csv").write_text("\n".join(truth) + "\n")
    write_latent_file(root / "cache" / f"{vid}.latent", vid, z)


class MotionCompensationStudy(TempDir, unittest.TestCase):
    def test_explains_the_cameras_motion_exactly(self):
        (self.tmp / "truth").mkdir()
        rows = [("v000", "success", "test"), ("v001", "success", "test"),
                ("v002", "ood", "test"), ("v003", "ood", "test")]
        write_manifest(self.tmp, rows)
        for vid, video_class, _ in rows:
            write_moving_dial(self.tmp, vid, 0.2 if video_class == "ood" else 0.0)
        text = run_study(self.tmp, "motion_compensation_study.py", "--manifest",
                         self.tmp / "manifest.yaml", "--truth", self.tmp / "truth", "--cache",
                         self.tmp / "cache").stdout
        # Without drift the moved frame is the next one: nothing of the change is left.
        self.assertIn("| success | success | 2 | 0.000 (0.000–0.000) | 0.000 (0.000–0.000) |",
                      text)
        # With it, only the drift is left, so the compensated error orders the classes
        # perfectly where the persistence error, mostly motion, need not; no failure videos, no
        # second contrast.
        self.assertIn("| compensated | max | 1.000 | – |", text)

    def test_samples_as_scipy_does(self):
        # Bilinear sampling with the edge cells continued outwards, against scipy.ndimage's
        # order-1 spline with mode "nearest", at random points in and around the grid.
        from scipy.ndimage import map_coordinates
        import motion_compensation_study as study
        rng = np.random.default_rng(5)
        grid = rng.normal(size=(3, 2, 9, 16))
        x = rng.uniform(-2.0, 17.0, size=(3, 9, 16))
        y = rng.uniform(-2.0, 10.0, size=(3, 9, 16))
        ours = study.bilinear(grid, x, y)
        for p in range(3):
            for c in range(2):
                np.testing.assert_allclose(
                    ours[p, c], map_coordinates(grid[p, c], [y[p], x[p]], order=1,
                                                mode="nearest"), rtol=0, atol=1e-12)

    def test_compares_only_the_cells_whose_source_is_inside_the_grid(self):
        # A pan by one cell (40 px) to the right with no zoom: the first column's source lies
        # outside the grid and is left out, every other cell of frame 1 is the cell left of it
        # in frame 0. Random latents: the compensated error is 0 on the 15 columns compared,
        # and persistence's is the mean squared difference of neighbouring columns there.
        import motion_compensation_study as study
        rng = np.random.default_rng(3)
        z0 = rng.normal(size=(1, 9, 16))
        z1 = np.concatenate([rng.normal(size=(1, 9, 1)), z0[:, :, :-1]], axis=2)
        persistence, compensated = study.pair_errors(
            np.stack([z0, z1]), np.array([[300, 180, 40], [340, 180, 40]], float), (640, 360))
        self.assertAlmostEqual(compensated[0], 0.0, places=12)
        self.assertAlmostEqual(persistence[0], float(np.mean((z1 - z0)[:, :, 1:] ** 2)),
                               places=12)


CEILING_CLASSES = ("success", "failure", "ood")


def write_ceiling_set(root, latents, split="train", skip=1):
    """A data set of studies/ceiling.py in `root`: manifest.yaml (fps 10; video ids c<class>k
    <k>, all in `split`) and the latent cache root/cache/tok, one file per video. latents:
    {class: [[T, C, h, w], ...]}. Returns its DATA_DIR:CACHE_DIR."""
    rows = [(f"{c}{k}", c, split) for c in CEILING_CLASSES for k in range(len(latents[c]))]
    write_manifest(root, rows, fps=10)
    for c in CEILING_CLASSES:
        for k, z in enumerate(latents[c]):
            write_latent_file(root / "cache" / "tok" / f"{c}{k}.latent", f"{c}{k}", z,
                              skip=skip)
    return f"{root}:{root / 'cache'}"


def separable_latents(rng, count, frames, window):
    """`count` videos of each class whose last `window` latent frames tell the class (success:
    noise of sd 0.1 around 0; failure: around 2 in channel 0; OOD: noise of sd 2) and whose
    earlier frames are noise of sd 20, the same in every class: features of the whole video
    would mostly see that noise."""
    def video(c):
        z = rng.normal(0.0, 20.0, size=(frames, 2, 1, 2))
        last = rng.normal(0.0, 2.0 if c == "ood" else 0.1, size=(window, 2, 1, 2))
        last[:, 0] += 2.0 if c == "failure" else 0.0
        z[frames - window:] = last
        return z
    return {c: [video(c) for _ in range(count)] for c in CEILING_CLASSES}


def identical_latents(rng, count, frames):
    """`count` random videos, each one given to every class: no feature can tell the classes."""
    videos = [rng.normal(size=(frames, 2, 1, 2)) for _ in range(count)]
    return {c: videos for c in CEILING_CLASSES}


def write_ceiling_scores(root, counts, frames, level):
    """root/frame_scores.csv (eval/result_files.cpp): the latent prediction error of both models
    for the videos of write_ceiling_set, skip 1, pair t ending at frame t + 1: `level[class]` in
    the last 2 s (fps 10: frames 10-29 of 30), and the levels the other way round before."""
    lines = ["# wmfc frame_scores format_version 1",
             "id,class,metric,model,pair,frame,time_s,score"]
    for i, c in enumerate(CEILING_CLASSES):
        for k in range(counts[c]):
            for model in ("success", "failure"):
                for t in range(frames - 1):
                    score = level[c] if t + 1 >= frames - 20 else level[CEILING_CLASSES[2 - i]]
                    lines.append(f"{c}{k},{c},latent_pred_error,{model},{t},{t + 1},"
                                 f"{(t + 1) / 10:g},{score + 0.01 * k}")
    (root / "frame_scores.csv").write_text("\n".join(lines) + "\n")
    return f"{root}:{root / 'frame_scores.csv'}"


class Ceiling(TempDir, unittest.TestCase):
    def ceiling(self, train, test, *more, check=True):
        args = [a for spec in train for a in ("--train", spec)]
        return run_study(self.tmp, "ceiling.py", *args, "--test", test, "--out",
                         self.tmp / "ceiling.json", "--trees", "50", *more, check=check)

    def result(self):
        return json.loads((self.tmp / "ceiling.json").read_text())

    def separable(self):
        """Two training sets (the second with data.skip 2: its 15 latent frames span 30 video
        frames) and a test split of 4 videos a class; 3 s at 10 fps, the last 2 s telling."""
        rng = np.random.default_rng(11)
        train = [write_ceiling_set(self.tmp / "seed1", separable_latents(rng, 6, 30, 20)),
                 write_ceiling_set(self.tmp / "seed2", separable_latents(rng, 6, 15, 10),
                                   skip=2)]
        test = write_ceiling_set(self.tmp / "main", separable_latents(rng, 4, 30, 20), "test")
        return train, test

    def test_takes_the_last_seconds_of_the_kept_frames(self):
        import ceiling
        # 10 fps, skip 2: kept frames 0, 2, …, 18. The last second holds the frames less than 10
        # video frames before 18 (⌈10/2⌉ = 5 kept frames), the last 0.5 s those less than 5
        # before it (⌈5/2⌉ = 3), the last 0.1 s the last frame alone; 5 s is the whole video.
        frames = np.arange(10) * 2
        self.assertEqual(list(frames[ceiling.in_last_seconds(frames, 18, 10, 1.0)]),
                         [10, 12, 14, 16, 18])
        self.assertEqual(list(frames[ceiling.in_last_seconds(frames, 18, 10, 0.5)]),
                         [14, 16, 18])
        self.assertEqual(list(frames[ceiling.in_last_seconds(frames, 18, 10, 0.1)]), [18])
        self.assertEqual(len(frames[ceiling.in_last_seconds(frames, 18, 10, 5.0)]), 10)

    def test_separable_classes_reach_100_on_each(self):
        train, test = self.separable()
        text = self.ceiling(train, test).stdout
        doc = self.result()
        self.assertEqual((doc["ood_total"], doc["fail_total"], doc["succ_total"], doc["mean"]),
                         (100.0, 100.0, 100.0, 100.0))
        # The model chosen is the one with the better cross-validation score.
        self.assertEqual(doc["cv_score"], max(doc["cv_scores"].values()))
        self.assertEqual(doc["cv_score"], 100.0)
        self.assertIn(f"| {doc['model']} | 100.00 | 100.00 | 100.00 | 100.00 |", text)

    def test_identical_features_give_chance(self):
        # Each test video appears once in every class, so whatever the model says of it is
        # right for exactly one of the three: the per-class accuracies add up to 100 %.
        rng = np.random.default_rng(12)
        train = [write_ceiling_set(self.tmp / "seed1", identical_latents(rng, 8, 30))]
        test = write_ceiling_set(self.tmp / "main", identical_latents(rng, 5, 30), "test")
        self.ceiling(train, test)
        doc = self.result()
        self.assertAlmostEqual(doc["ood_total"] + doc["fail_total"] + doc["succ_total"], 100.0,
                               places=9)
        self.assertAlmostEqual(doc["mean"], 100.0 / 3, places=9)
        self.assertLess(doc["cv_score"], 60.0)

    def test_frame_scores_add_the_mean_of_the_last_seconds(self):
        rng = np.random.default_rng(13)
        counts = {"success": 6, "failure": 6, "ood": 6}
        level = {"success": 0.1, "failure": 0.5, "ood": 1.0}
        train = write_ceiling_set(self.tmp / "seed1", identical_latents(rng, 6, 30))
        test = write_ceiling_set(self.tmp / "main", identical_latents(rng, 6, 30), "test")
        scores = [write_ceiling_scores(self.tmp / "seed1", counts, 30, level),
                  write_ceiling_scores(self.tmp / "main", counts, 30, level)]
        self.ceiling([train], test, "--frame-scores", scores[0], "--frame-scores", scores[1])
        doc = self.result()
        self.assertEqual(doc["mean"], 100.0)
        self.assertEqual(doc["features"]["frame_scores"],
                         ["latent_pred_error/failure", "latent_pred_error/success"])
        # Every data set needs its scores.
        process = self.ceiling([train], test, "--frame-scores", scores[1], check=False)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn(f"--frame-scores: none given for {self.tmp / 'seed1'}", process.stderr)

    def test_refuses_the_test_data_as_training_data(self):
        train, test = self.separable()
        process = self.ceiling([train[0], test], test, check=False)
        self.assertEqual(process.returncode, 1)
        self.assertIn(f"--train {self.tmp / 'main'}: is the --test data set", process.stderr)
        # Another manifest that names a test video's file is refused too.
        copy = self.tmp / "copy"
        copy.mkdir()
        (copy / "manifest.yaml").write_text(
            (self.tmp / "seed1" / "manifest.yaml").read_text() +
            f"  - {{id: t0, path: {self.tmp / 'main' / 'videos' / 'ood0.mp4'}, class: ood, "
            "split: train, fps: 10, onset_s: 2.5}\n")
        process = self.ceiling([f"{copy}:{self.tmp / 'seed1' / 'cache'}"], test, check=False)
        self.assertEqual(process.returncode, 1)
        self.assertIn(f"--train {copy}: video t0 ({self.tmp / 'main' / 'videos' / 'ood0.mp4'}) "
                      "is test video ood0", process.stderr)
        self.assertFalse((self.tmp / "ceiling.json").exists())

    def test_writes_the_result_as_json(self):
        train, test = self.separable()
        self.ceiling(train, test, "--last-seconds", "1.5", "--pca-dims", "3")
        doc = self.result()
        self.assertEqual(sorted(doc), sorted([
            "format_version", "kind", "ood_total", "fail_total", "succ_total", "mean", "model",
            "cv_score", "cv_scores", "folds", "seed", "train_videos", "test_videos",
            "features", "train_data", "test_data"]))
        self.assertEqual((doc["kind"], doc["format_version"]), ("wmfc-ceiling", 1))
        self.assertEqual(doc["cv_score"], doc["cv_scores"][doc["model"]])
        self.assertEqual(sorted(doc["cv_scores"]), ["logistic_regression", "random_forest"])
        self.assertEqual(doc["train_videos"], {"success": 12, "failure": 12, "ood": 12})
        self.assertEqual(doc["test_videos"], {"success": 4, "failure": 4, "ood": 4})
        self.assertEqual(doc["features"], {"last_seconds": 1.5, "latent_values": 4,
                                           "pca_dims": 3, "frame_scores": []})
        self.assertEqual(doc["folds"], 5)
        self.assertEqual(doc["test_data"], str(self.tmp / "main"))
        self.assertEqual([p.name for p in self.tmp.iterdir() if p.name.startswith(".")], [])

    def test_names_what_is_missing(self):
        rng = np.random.default_rng(14)
        train, test = self.separable()
        cases = []
        # No test split, a test split without OOD, a missing cache, a missing manifest.
        write_ceiling_set(self.tmp / "all_train", separable_latents(rng, 2, 30, 20))
        cases.append((f"{self.tmp / 'all_train'}:{self.tmp / 'all_train' / 'cache'}",
                      f"{self.tmp / 'all_train' / 'manifest.yaml'}: no test videos"))
        latents = separable_latents(rng, 2, 30, 20)
        latents["ood"] = []
        cases.append((write_ceiling_set(self.tmp / "no_ood", latents, "test"),
                      f"{self.tmp / 'no_ood' / 'manifest.yaml'}: no ood videos among its test "
                      "split"))
        cases.append((f"{self.tmp / 'main'}:{self.tmp / 'nowhere'}",
                      f"{self.tmp / 'nowhere'}: not a latent cache folder"))
        cases.append((f"{self.tmp / 'nowhere'}:{self.tmp / 'main' / 'cache'}",
                      f"{self.tmp / 'nowhere' / 'manifest.yaml'}: cannot open file"))
        for spec, message in cases:
            process = self.ceiling(train, spec, check=False)
            self.assertEqual(process.returncode, 1, spec)
            self.assertIn(message, process.stderr)


# The effective overrides of every ablation variant: the --set strings the variants were
# bash strings of in the ablation.sh before experiments/ablation/ (commit 4d18ece), final values,
# paths relative to the repository. Every variant file must resolve, as wmfc resolves it, to the
# configuration of experiments/paper.yaml with these overrides.
PAPER_DATA = {"data.manifest": "data/paper/manifest.yaml", "data.resolution": "[256, 144]",
              "cache.dir": "runs/paper/256x144/cache",
              "tokenizer.checkpoint": "runs/paper/256x144/tokenizer/tokenizer.pt"}
FLAT = {"world_model.bottleneck_width": "0", "world_model.width": "48"}
UNET = {"world_model.bottleneck_width": "128", "world_model.width": "64"}
LATENT = {"train.objective": "latent", "train.epochs": "60"}
RESIDUAL, DIRECT = {"world_model.residual": "true"}, {"world_model.residual": "false"}


def history(k):
    return {"world_model.history": str(k)}


def pool(name, epochs):
    return {"data.manifest": f"data/{name}/manifest.yaml", "train.epochs": str(epochs)}


LR, CONTRAST = {"train.lr": "0.0003"}, {"train.contrast.weight": "1"}
UNET_RES_K2 = {**PAPER_DATA, **UNET, **RESIDUAL, **history(2), **LATENT}
EXPECTED_VARIANTS = {
    "flat_res_k1": {**PAPER_DATA, **FLAT, **RESIDUAL, **history(1)},
    "flat_res_k1_head": {**PAPER_DATA, **FLAT, **RESIDUAL, **history(1),
                         "world_model.class_head": "true", "train.head_weight": "1.0"},
    "flat_res_k2": {**PAPER_DATA, **FLAT, **RESIDUAL, **history(2), **LATENT},
    "unet_dir_k1": {**PAPER_DATA, **UNET, **DIRECT, **history(1), **LATENT},
    "unet_dir_k2": {**PAPER_DATA, **UNET, **DIRECT, **history(2), **LATENT},
    "unet_res_k2": UNET_RES_K2,
    "unet_dir_k2_pool": {**UNET_RES_K2, **DIRECT, **pool("pooled", 20)},
    "unet_res_k2_pool": {**UNET_RES_K2, **pool("pooled", 20)},
    "unet_res_k2_pool_lr3e-4": {**UNET_RES_K2, **pool("pooled", 20), **LR},
    "unet_res_k2_pool_lr3e-4_contrast": {**UNET_RES_K2, **pool("pooled", 20), **LR, **CONTRAST},
    "unet_res_k2_pool2_lr3e-4_contrast": {**UNET_RES_K2, **pool("pooled2", 10), **LR,
                                          **CONTRAST},
    "unet_res_k2_pool3_lr3e-4_contrast": {**UNET_RES_K2, **pool("pooled3", 5), **LR, **CONTRAST},
    "unet_res_k2_pool3_lr3e-4_contrast_e10": {**UNET_RES_K2, **pool("pooled3", 10), **LR,
                                              **CONTRAST},
    "unet_res_k2_pool3_lr3e-4_contrast_e20": {**UNET_RES_K2, **pool("pooled3", 20), **LR,
                                              **CONTRAST},
    "unet_res_k2_pool4_lr3e-4_contrast": {**UNET_RES_K2, **pool("pooled4", 5), **LR, **CONTRAST},
    "unet_res_k2_skip5_pool": {**UNET_RES_K2, **pool("pooled", 60), **LR, "data.skip": "5",
                               "data.trim_frames": "20"},
    "unet_res_k2_skip10_pool": {**UNET_RES_K2, **pool("pooled", 60), **LR, "data.skip": "10",
                                "data.trim_frames": "10"},
}


class AblationVariants(unittest.TestCase):
    FOLDER = ROOT / "experiments" / "ablation"
    maxDiff = None  # a variant's configuration against the one it should have, line by line

    def test_the_variant_files_are_those_pinned_here(self):
        files = sorted(p.stem for p in self.FOLDER.glob("*.yaml") if not p.name.startswith("_"))
        self.assertEqual(files, sorted(EXPECTED_VARIANTS))

    @unittest.skipUnless(WMFC, NEEDS_WMFC)
    def test_every_variant_sets_the_overrides_it_had_as_a_bash_string(self):
        # wmfc's resolved configuration of the variant file against that of the main job's
        # configuration (paper.yaml over common.yaml) with the variant's --set strings: every
        # key, default and path alike, as the commands of the variant run with it.
        paper = ROOT / "experiments" / "paper.yaml"
        names = list(EXPECTED_VARIANTS)
        with ThreadPoolExecutor(os.cpu_count() or 1) as pool:  # 34 runs of wmfc
            resolved = pool.map(lambda name: config_show(self.FOLDER / f"{name}.yaml"), names)
            wanted = pool.map(lambda name: config_show(paper, EXPECTED_VARIANTS[name].items()),
                              names)
            for name, variant, paper_with_sets in zip(names, resolved, wanted):
                with self.subTest(variant=name):
                    self.assertEqual(variant, paper_with_sets)
                    # The rest is the main job's configuration.
                    self.assertEqual(yaml.safe_load(variant)["calibration"]["quantile_method"],
                                     "empirical")

    @unittest.skipUnless(WMFC, "needs WMFC_BINARY (ctest sets it)")
    def test_wmfc_takes_every_variant(self):
        # wmfc reads the whole configuration (unknown keys and bad values are errors naming the
        # file) before it looks for the run folder, which does not exist here.
        for path in sorted((ROOT / "experiments" / "ablation").glob("[!_]*.yaml")):
            with self.subTest(variant=path.stem):
                missing = Path("/nonexistent/wmfc-studies-run")
                process = subprocess.run(
                    [WMFC, "predictors", "-c", str(path), "--set", "train.class=success",
                     "--set", f"train.out={missing}", "--split", "calib", "--latent-only"],
                    capture_output=True, text=True, cwd=ROOT)
                self.assertNotEqual(process.returncode, 0)
                self.assertIn(f"{missing}: ", process.stderr)
                self.assertNotIn("unknown key", process.stderr)


FAKE_WMFC = '''#!/usr/bin/python3
# A stand-in for wmfc that logs its arguments and writes what studies/ablation.sh reads next;
# `config show` it hands to the real wmfc (FAKE_WMFC_REAL), whose answer the driver reads.
import json, os, sys
from pathlib import Path
sys.path.insert(0, {tests!r})
from fixtures import accuracy_csv, predictor_report, write_manifest
args = sys.argv[1:]
with open(os.environ["FAKE_WMFC_LOG"], "a") as log:
    log.write(json.dumps(args) + "\\n")
if args[:2] == ["config", "show"]:
    real = os.environ.get("FAKE_WMFC_REAL") or sys.exit("fake wmfc: no FAKE_WMFC_REAL")
    os.execv(real, [real, *args])
sets = dict(args[i + 1].split("=", 1) for i, a in enumerate(args) if a == "--set")
def write(path, text):
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(text)
if args[0] == "synth":
    write_manifest(args[args.index("--out") + 1], [
        ("v000", "success", "train"), ("v001", "failure", "train"), ("v002", "success", "val"),
        ("v003", "failure", "val"), ("v004", "success", "calib"), ("v005", "failure", "calib"),
        ("v006", "success", "test"), ("v007", "ood", "test")])
elif args[:2] == ["tokenizer", "train"]:
    write(Path(sets["train.out"]) / "tokenizer.pt", "")
elif args[0] == "train":
    write(Path(sets["train.out"]) / "predictors.json", "{{}}")
elif args[0] == "predictors":
    model = sets["train.class"]
    other = "failure" if model == "success" else "success"
    write(Path(sets["train.out"]) / "predictors_latent_calib.json",
          json.dumps(predictor_report(model, "calib", {{model: 0.9, other: 1.1}})))
elif args[0] == "calibrate":
    write(sets["calibration.bands"], "{{}}")
elif args[0] == "eval":
    write(Path(sets["eval.out"]) / "accuracy.csv", accuracy_csv([
        (0.9, "latent_pred_error", 5, 6, 7, 10, 3, 30), (0.9, "frame_stats", 8, 6, 2, 10, 3, 30)]))
'''


class AblationDriver(TempDir, unittest.TestCase):
    """studies/ablation.sh against a fake wmfc (FAKE_WMFC) that logs each command; the variants'
    values come from the real wmfc's `config show` (WMFC_BINARY)."""

    def setUp(self):
        super().setUp()
        self.fake = self.tmp / "wmfc"
        self.fake.write_text(FAKE_WMFC.format(tests=str(Path(__file__).resolve().parent)))
        self.fake.chmod(0o755)
        self.log = self.tmp / "wmfc.log"
        variants = self.tmp / "variants"
        variants.mkdir()
        (variants / "_base.yaml").write_text(
            f"base: {ROOT / 'experiments' / 'paper.yaml'}\n"
            "data: {manifest: ../paper/manifest.yaml, resolution: [256, 144]}\n"
            "cache: {dir: ../cache}\n"
            "tokenizer: {checkpoint: ../tokenizer/tokenizer.pt}\n")
        (variants / "small.yaml").write_text("base: _base.yaml\nworld_model: {width: 8}\n")
        (variants / "small_pool.yaml").write_text(
            "base: small.yaml\ndata: {manifest: ../pooled/manifest.yaml}\n")
        self.variants = [variants / "small.yaml", variants / "small_pool.yaml"]

    def drive(self, *args, check=True):
        env = {k: v for k, v in os.environ.items() if not k.startswith("WMFC_")}
        env.update(WMFC_BINARY=str(self.fake), FAKE_WMFC_LOG=str(self.log), FAKE_WMFC_REAL=WMFC,
                   PYTHONPATH=str(no_torch_path(self.tmp)), PYTHONDONTWRITEBYTECODE="1")
        if self.log.exists():
            self.log.unlink()
        process = subprocess.run(
            [str(STUDIES / "ablation.sh"), "--runs", str(self.tmp / "runs"), "--data",
             str(self.tmp / "paper"), "--select", str(self.tmp / "select"), "--extra",
             str(self.tmp / "extra"), *map(str, args)],
            capture_output=True, text=True, env=env, cwd=self.tmp)
        if check:
            self.assertEqual(process.returncode, 0, process.stderr)
        commands = ([json.loads(line) for line in self.log.read_text().splitlines()]
                    if self.log.exists() else [])
        return process, commands

    def path(self, text):
        """A path as the driver passes it (relative to the repository) made absolute."""
        return Path(os.path.normpath(ROOT / text))

    @unittest.skipUnless(WMFC, NEEDS_WMFC)
    def test_runs_the_variant_files_it_is_given(self):
        # The variant files relative to the caller's folder, as a user would give them.
        process, commands = self.drive("--test", "one_sided", "--set", "train.epochs=2",
                                       *(p.relative_to(self.tmp) for p in self.variants))
        runs = self.tmp / "runs"
        # The data sets: the paper-scale data (default seed), the selection set (seed 7), no
        # further set for `pooled`; the tokenizer once, on DATA, where the variant names it.
        synth = [c for c in commands if c[0] == "synth"]
        self.assertEqual(synth, [
            ["synth", "--config", "experiments/synth.yaml", "--scale", "paper", "--out",
             str(self.tmp / "paper")],
            ["synth", "--config", "experiments/synth.yaml", "--scale", "paper", "--seed", "7",
             "--out", str(self.tmp / "select")]])
        tokenizer = [c for c in commands if c[0] == "tokenizer"]
        self.assertEqual(len(tokenizer), 1)
        sets = dict(tokenizer[0][i + 1].split("=", 1) for i, a in enumerate(tokenizer[0])
                    if a == "--set")
        self.assertEqual(tokenizer[0][:4], ["tokenizer", "train", "-c", "experiments/tokenizer.yaml"])
        self.assertEqual(sets["data.manifest"], f"{self.tmp}/paper/manifest.yaml")
        self.assertEqual(sets["data.resolution"], "[256, 144]")
        self.assertEqual(self.path(sets["cache.dir"]), self.tmp / "cache")
        self.assertEqual(self.path(sets["tokenizer.checkpoint"]),
                         self.tmp / "tokenizer" / "tokenizer.pt")
        self.assertEqual(self.path(sets["train.out"]), self.tmp / "tokenizer")
        # The selection set's test videos only, and the pool of DATA's videos and SELECT's
        # train, val and calib success and failure videos.
        self.assertEqual(pooled_videos(self.tmp / "select" / "manifest_test.yaml"),
                         {"v006": ("test", self.tmp / "select/videos/v006.mp4"),
                          "v007": ("test", self.tmp / "select/videos/v007.mp4")})
        self.assertEqual(list(pooled_videos(self.tmp / "pooled" / "manifest.yaml")),
                         [f"v00{i}" for i in range(8)] + [f"select_v00{i}" for i in range(6)])
        # The variants' values, asked of `wmfc config show` with the --set of the command line:
        # the resolution only where the tokenizer is trained.
        keys = ["data.manifest", "tokenizer.checkpoint", "cache.dir"]
        self.assertEqual([c for c in commands if c[0] == "config"],
                         [["config", "show", "-c", str(variant), "--set", "train.epochs=2",
                           "--key", key]
                          for variant, keys in ((self.variants[0], keys + ["data.resolution"]),
                                                (self.variants[1], keys)) for key in keys])
        # Every command of a variant takes its file with -c, the --set of the command line, then
        # its own settings. The cache, outside the repository, as wmfc prints it: absolute.
        small = [c[1:] for c in commands if c[1:3] == ["-c", str(self.variants[0])]]
        select_cache = f"cache.dir={self.tmp / 'cache'}_select"
        common = ["-c", str(self.variants[0]), "--set", "train.epochs=2"]
        model = {m: ["--set", f"train.class={m}", "--set", f"train.out={runs}/small/{m}"]
                 for m in ("success", "failure")}
        bands = ["--set", f"calibration.success_run={runs}/small/success",
                 "--set", f"calibration.failure_run={runs}/small/failure",
                 "--set", "calibration.test=one_sided",
                 "--set", f"calibration.bands={runs}/small/one_sided/bands.json"]
        self.assertEqual([c[0] for c in commands if c[1:3] == ["-c", str(self.variants[0])]],
                         ["encode", "encode", "train", "predictors", "train", "predictors",
                          "calibrate", "eval"])
        self.assertEqual(small, [
            common,
            common + ["--set", f"data.manifest={self.tmp}/select/manifest_test.yaml",
                      "--set", select_cache],
            common + model["success"] + ["--overwrite"],
            common + model["success"] + ["--split", "calib", "--latent-only"],
            common + model["failure"] + ["--overwrite"],
            common + model["failure"] + ["--split", "calib", "--latent-only"],
            common + bands,
            common + bands + ["--set", f"data.manifest={self.tmp}/select/manifest_test.yaml",
                              "--set", select_cache,
                              "--set", f"eval.out={runs}/small/one_sided/select",
                              "--quantile", "0.9", "0.95", "1.0"]])
        self.assertEqual((runs / "small" / "variant.txt").read_text(), f"{self.variants[0]}\n")
        self.assertTrue((runs / "small_pool" / "success" / "train_seconds.txt").is_file())
        # The table of both variants (the fake's predictors: 0.9 own, 1.1 other).
        for name in ("small", "small_pool"):
            self.assertIn(f"| {name} | 0.900 / 1.100 | 0.900 / 1.100 |", process.stdout)
        self.assertNotIn("two-sided", process.stdout)

        # Again: the trained models, bands and tables are kept; the reports are made again.
        _, again = self.drive("--test", "one_sided", *self.variants)
        self.assertEqual(sorted({c[0] for c in again}), ["config", "encode", "predictors"])

    def test_names_what_it_cannot_run(self):
        process, _ = self.drive(check=False)
        self.assertEqual(process.returncode, 2)
        self.assertIn("no variant files", process.stderr)
        process, _ = self.drive(self.tmp / "missing.yaml", check=False)
        self.assertEqual(process.returncode, 2)
        self.assertIn(f"{self.tmp / 'missing.yaml'}: not a variant file", process.stderr)
        other = self.tmp / "other"
        other.mkdir()
        (other / "small.yaml").write_text("base: ../variants/small.yaml\n")
        process, _ = self.drive(self.variants[0], other / "small.yaml", check=False)
        self.assertEqual(process.returncode, 2)
        self.assertIn("two variant files named small.yaml", process.stderr)
        process, _ = self.drive("--runs", check=False)
        self.assertEqual(process.returncode, 2)
        self.assertIn("--runs needs a value", process.stderr)

    @unittest.skipUnless(WMFC, NEEDS_WMFC)
    def test_names_a_data_set_it_cannot_make(self):
        (self.tmp / "variants" / "elsewhere.yaml").write_text(
            "base: small.yaml\ndata: {manifest: ../nowhere/manifest.yaml}\n")
        process, commands = self.drive(self.tmp / "variants" / "elsewhere.yaml", check=False)
        self.assertEqual(process.returncode, 2)
        self.assertRegex(process.stderr, r"nowhere/manifest\.yaml: no such data set")
        self.assertFalse([c for c in commands if c[0] in ("train", "encode")])



def write_decisions(folder, decisions, quantile=0.9, readout="end"):
    """eval's per_video.csv (format 3; the columns select_detector.py reads, the others empty)
    and accuracy.json's readout. decisions: {metric: [(class, scenario, decision, undecided)]}."""
    folder.mkdir(parents=True, exist_ok=True)
    header = ["id", "class", "scenario", "metric", "quantile", "decision_at_detection",
              "decision_at_end", "undecided"]
    lines = ["# wmfc per_video format_version 3", ",".join(header)]
    for metric, rows in decisions.items():
        for i, (cls, scenario, decision, undecided) in enumerate(rows):
            other = "success" if decision != "success" else "failure"
            at_detection, at_end = (other, decision) if readout == "end" else (decision, other)
            lines.append(",".join([f"v{i:03d}", cls, scenario, metric, f"{quantile:g}",
                                   at_detection, at_end, "1" if undecided else "0"]))
    (folder / "per_video.csv").write_text("\n".join(lines) + "\n")
    (folder / "accuracy.json").write_text(json.dumps({"kind": "wmfc-accuracy",
                                                      "readout": readout}))


def videos(success, failure, ood):
    """Decisions of 2 success, 2 failure and 2 OOD videos per OOD scenario (glare, blur): each
    argument maps a scenario (or the class) to how many of its videos are decided right."""
    rows = []
    for cls, right in (("success", success), ("failure", failure)):
        rows += [(cls, cls, cls if i < right else "ood", False) for i in range(2)]
    for scenario in ("glare", "blur"):
        rows += [("ood", scenario, "ood" if i < ood[scenario] else "success", i >= ood[scenario])
                 for i in range(2)]
    return rows


class SelectDetector(TempDir, unittest.TestCase):
    """Two configurations with two metrics each: `a/x` is best on the whole selection set, `b/y`
    once glare is left out of it (its blur videos are right, its glare ones wrong)."""

    def write_runs(self):
        sets = {
            "a": {"x": videos(2, 2, {"glare": 2, "blur": 1}), "y": videos(1, 1, {"glare": 0, "blur": 0})},
            "b": {"x": videos(2, 1, {"glare": 0, "blur": 0}), "y": videos(2, 2, {"glare": 0, "blur": 2})},
        }
        for config, decisions in sets.items():
            write_decisions(self.tmp / "runs" / config / "select", decisions)
            # The test split: a/x gets every glare video wrong, b/y every glare one right.
            write_decisions(self.tmp / "runs" / config / "test", {
                "x": videos(2, 2, {"glare": 0 if config == "a" else 1, "blur": 2}),
                "y": videos(2, 2, {"glare": 2 if config == "b" else 1, "blur": 0}),
            }, readout="detection")

    def test_chooses_on_the_selection_set_and_leaves_each_condition_out(self):
        self.write_runs()
        out = self.tmp / "choice.json"
        text = run_study(self.tmp, "select_detector.py", self.tmp / "runs", "--out", out).stdout
        self.assertIn("Chosen on the selection set: **a/x**", text)
        # a/x on the whole selection set: success 100, failure 100, OOD 3/4 → mean 91.7; one
        # (0,0) of 8 videos.
        self.assertIn("| a/x | 75.0 | 100.0 | 100.0 | 91.7 | 12.5 |", text)
        doc = json.loads(out.read_text())
        self.assertEqual(doc["kind"], "wmfc-detector-choice")
        self.assertEqual(doc["chosen"], "a/x")
        self.assertAlmostEqual(doc["sets"]["test"]["per_class"]["ood"], 50.0)
        self.assertNotIn("confirm", doc["sets"])
        # Glare left out: a/x has OOD 1/2 on blur (mean 83.3), b/y 2/2 (mean 100) → b/y, whose
        # glare videos of the test split are all right; blur left out: a/x (glare 2/2).
        self.assertEqual(doc["left_out"]["glare"], {"chosen": "b/y", "test": 100.0,
                                                    "confirm": None})
        self.assertEqual(doc["left_out"]["blur"]["chosen"], "a/x")
        self.assertEqual(doc["left_out"]["blur"]["test"], 100.0)

    def test_needs_a_selection_and_a_test_folder(self):
        self.write_runs()
        import shutil
        shutil.rmtree(self.tmp / "runs" / "b" / "test")
        process = run_study(self.tmp, "select_detector.py", self.tmp / "runs", check=False)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn(f"{self.tmp / 'runs' / 'b' / 'test'}: missing (every configuration needs "
                      "select/ and test/)", process.stderr)

class Registered(unittest.TestCase):
    def test_every_test_case_runs_under_ctest(self):
        # tests/studies/CMakeLists.txt names each test case: a case it misses would never run
        # in ./scripts/test.sh.
        # And each case it names exists: a case left there after it was removed would fail.
        import test_wmfc_outputs
        cmake = (Path(__file__).parent / "CMakeLists.txt").read_text()
        listed = set(re.findall(r"\b(test_\w+)\.(\w+)\b", cmake))
        cases = set()
        for module in (__import__(__name__), test_wmfc_outputs):
            for name in dir(module):
                case = getattr(module, name)
                if isinstance(case, type) and issubclass(case, unittest.TestCase) and \
                        case.__module__ == module.__name__:
                    cases.add((module.__name__, name))
        self.assertEqual(sorted(listed), sorted(cases))


if __name__ == "__main__":
    unittest.main()

"""studies/wmfc_outputs.py, the studies' one reader of wmfc's files, on files written as wmfc
writes them (fixtures.py)."""
import json
import os
import unittest

import numpy as np

from fixtures import TempDir, write_latent_file, write_manifest
from wmfc_outputs import (DataError, LatentFolder, read_csv, read_frame_scores, read_latent_file,
                          read_manifest, split_manifest, as_test_manifest, write_json,
                          write_manifest as write_manifest_of)


class LatentFiles(TempDir, unittest.TestCase):
    def test_reads_float32_and_float16_payloads_in_their_shape(self):
        z = np.arange(2 * 3 * 2 * 4, dtype=np.float32).reshape(2, 3, 2, 4) / 8
        write_latent_file(self.tmp / "a.latent", "a", z)
        write_latent_file(self.tmp / "b.latent", "b", z, fp16=True)
        for name in ("a", "b"):
            header, latents = read_latent_file(self.tmp / f"{name}.latent")
            self.assertEqual(header["video_id"], name)
            self.assertEqual(latents.dtype, np.float32)
            np.testing.assert_array_equal(latents, z)  # multiples of 1/8 are exact in float16

    def test_refuses_a_truncated_or_foreign_file(self):
        z = np.zeros((2, 1, 1, 2))
        write_latent_file(self.tmp / "a.latent", "a", z)
        data = (self.tmp / "a.latent").read_bytes()
        (self.tmp / "short.latent").write_bytes(data[:-4])
        with self.assertRaisesRegex(DataError, r"short\.latent: payload is 12 bytes, expected 16"):
            read_latent_file(self.tmp / "short.latent")
        (self.tmp / "other.latent").write_bytes(b"NOTLATNT" + data[8:])
        with self.assertRaisesRegex(DataError, r"other\.latent: not a wmfc latent file"):
            read_latent_file(self.tmp / "other.latent")
        write_latent_file(self.tmp / "nan.latent", "nan", np.full((2, 1, 1, 2), np.nan))
        with self.assertRaisesRegex(DataError, "NaN or Inf"):
            read_latent_file(self.tmp / "nan.latent")

    def test_a_folder_finds_each_video_by_its_header_and_refuses_two_files(self):
        write_latent_file(self.tmp / "tok1" / "256x144" / "v_0.latent", "v/0",
                          np.ones((2, 1, 1, 1)), skip=3)
        folder = LatentFolder(self.tmp / "tok1")
        self.assertEqual(folder.latents("v/0").dtype, np.float64)  # ids a file name mangles
        np.testing.assert_array_equal(folder.latents("v/0"), np.ones((2, 1, 1, 1)))
        self.assertEqual(folder.header("v/0")["key"]["skip"], 3)
        self.assertEqual(folder.header("v/0")["shape"], [2, 1, 1, 1])
        write_latent_file(self.tmp / "tok2" / "256x144" / "v_0.latent", "v/0", np.ones((2, 1, 1, 1)))
        with self.assertRaisesRegex(DataError, "2 latent files for video v/0"):
            LatentFolder(self.tmp).latents("v/0")
        with self.assertRaisesRegex(DataError, "0 latent files for video v1"):
            folder.latents("v1")
        with self.assertRaisesRegex(DataError, "0 latent files for video v1"):
            folder.header("v1")


class CsvFiles(TempDir, unittest.TestCase):
    def write(self, text):
        (self.tmp / "f.csv").write_text(text)
        return self.tmp / "f.csv"

    def test_reads_the_rows_of_the_kind_asked_for(self):
        path = self.write("# wmfc frame_scores format_version 1\n"
                          "id,class,metric,model,pair,frame,time_s,score\n"
                          "v0,ood,latent_pred_error,success,0,1,0.1,0.5\n"
                          "v0,ood,latent_pred_error,success,1,2,0.2,inf\n")
        self.assertEqual(read_frame_scores(path),
                         {("latent_pred_error", "success"): {"v0": ("ood", [(1, 0.5),
                                                                             (2, float("inf"))])}})
        with self.assertRaisesRegex(DataError, "is a wmfc frame_scores file, expected per_video"):
            read_csv(path, "per_video")

    def test_refuses_a_newer_version_and_a_file_without_its_header(self):
        with self.assertRaisesRegex(DataError, "per_video format version 4 is newer"):
            read_csv(self.write("# wmfc per_video format_version 4\nid\n"), "per_video")
        with self.assertRaisesRegex(DataError, "not a wmfc per_video file"):
            read_csv(self.write("id,class\n"), "per_video")


class Manifests(TempDir, unittest.TestCase):
    def test_reads_the_videos_as_wmfc_does_and_writes_them_back(self):
        write_manifest(self.tmp, [("007", "success", "train"), ("v1", "ood", "test")], fps=12.5)
        videos = read_manifest(self.tmp / "manifest.yaml")
        # Text stays text (yaml-cpp gives wmfc the scalar "007"); numbers are numbers.
        self.assertEqual(videos[0], {"id": "007", "path": "videos/007.mp4", "class": "success",
                                     "split": "train", "fps": 12.5, "onset_s": 2.5,
                                     "scenario": "success"})
        write_manifest_of(self.tmp / "copy.yaml", videos)
        self.assertEqual(read_manifest(self.tmp / "copy.yaml"), videos)
        self.assertIn("- {id: '007', path: videos/007.mp4, class: success, split: train, "
                      "fps: 12.5, onset_s: 2.5, scenario: success}",
                      (self.tmp / "copy.yaml").read_text())
        out = split_manifest(self.tmp, "test")
        self.assertEqual(out, self.tmp / "manifest_test.yaml")
        self.assertEqual([v["id"] for v in read_manifest(out)], ["v1"])
        every = as_test_manifest(self.tmp)
        self.assertEqual(every, self.tmp / "manifest_as_test.yaml")
        original = read_manifest(self.tmp / "manifest.yaml")
        self.assertEqual([v["id"] for v in read_manifest(every)], [v["id"] for v in original])
        self.assertEqual({v["split"] for v in read_manifest(every)}, {"test"})
        self.assertGreater(len({v["split"] for v in original}), 1)

    def test_names_what_is_wrong(self):
        path = self.tmp / "m.yaml"
        path.write_text("videos:\n  - {id: a, path: a.mp4, class: good, split: train, fps: 1, "
                        "onset_s: 0}\n")
        with self.assertRaisesRegex(DataError, r"m\.yaml: videos\[0\] \(a\): unknown class 'good'"):
            read_manifest(path)
        path.write_text("videos:\n  - {id: a, path: a.mp4, class: ood, split: test, fps: 1, "
                        "onset_s: 0, colour: red}\n")
        with self.assertRaisesRegex(DataError, r"videos\[0\]\.colour: unknown key"):
            read_manifest(path)
        path.write_text("format_version: 2\nvideos: []\n")
        with self.assertRaisesRegex(DataError, "manifest format version 2 is newer"):
            read_manifest(path)


class JsonResults(TempDir, unittest.TestCase):
    def test_writes_atomically_with_ordinary_permissions(self):
        path = self.tmp / "result.json"
        path.write_text("old")
        write_json(path, {"kind": "x", "values": [1, 2.5]})
        self.assertEqual(json.loads(path.read_text()), {"kind": "x", "values": [1, 2.5]})
        umask = os.umask(0)
        os.umask(umask)
        self.assertEqual(path.stat().st_mode & 0o777, 0o666 & ~umask)  # not mkstemp's 0600
        # A value JSON cannot hold is refused before anything is written.
        with self.assertRaises(ValueError):
            write_json(path, {"mean": float("nan")})
        self.assertEqual([p.name for p in self.tmp.iterdir()], ["result.json"])
        self.assertEqual(json.loads(path.read_text()), {"kind": "x", "values": [1, 2.5]})


if __name__ == "__main__":
    unittest.main()

"""scripts/print_verdict.py: the lines it prints for a verdict.json, and its refusals."""
import json
import os
import subprocess
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "print_verdict.py")

VERDICT = {
    "kind": "wmfc-verdict", "format_version": 1, "detector": "latent_pred_error",
    "ood_total": 3.7735849056603774, "fail_total": 27.027027027027028,
    "succ_total": 44.44444444444444, "mean": 25.08168545904395, "undecided": 112,
    "videos": 135, "band": "functional", "test": "one_sided", "method": "empirical",
    "quantile": 0.9,
    "baseline": {"detector": "frame_stats", "ood_total": 62.264150943396224,
                 "fail_total": 54.054054054054056, "succ_total": None, "mean": None,
                 "undecided": 82, "videos": 135},
    "ceiling": None,
}


def run(*args):
    return subprocess.run(["/usr/bin/python3", SCRIPT, *args], capture_output=True, text=True)


class PrintVerdict(unittest.TestCase):
    def write(self, folder, doc):
        path = os.path.join(folder, "verdict.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(doc, f)
        return path

    def test_prints_the_detector_the_baseline_and_the_ceiling(self):
        with tempfile.TemporaryDirectory() as folder:
            path = self.write(folder, VERDICT)
            r = run(path)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(r.stdout.splitlines(), [
                "The detector (eval.detector: latent_pred_error, functional band, one-sided test) "
                "at q = 0.90: OOD 3.8 / Fail 27.0 / Succ 44.4 % (mean 25.1); 112 of 135 videos "
                "inside both bands (undecided).",
                "Frame-statistics baseline, calibrated and decided the same way: "
                "OOD 62.3 / Fail 54.1 / Succ - %.",
                f"(from {path})"])
            windowed = run(self.write(folder, dict(VERDICT, band_window=30)))
            self.assertTrue(windowed.stdout.startswith(
                "The detector (eval.detector: latent_pred_error, functional band over 30-pair "
                "means, one-sided test) at q = 0.90:"), windowed.stdout)
            last = run(self.write(folder, dict(VERDICT, band_window=30, band_statistic="last")))
            self.assertTrue(last.stdout.startswith(
                "The detector (eval.detector: latent_pred_error, functional band over 30-pair "
                "means, the last value, one-sided test) at q = 0.90:"), last.stdout)
            pair = run(self.write(folder, dict(VERDICT, band_window=30, band_statistic="last",
                                               band_reference="pair")))
            self.assertTrue(pair.stdout.startswith(
                "The detector (eval.detector: latent_pred_error, functional band over 30-pair "
                "means, the last value, each pair against the calibration videos at that pair, "
                "one-sided test) at q = 0.90:"), pair.stdout)
            with_ceiling = dict(VERDICT, ceiling={"ood_total": 58.5, "fail_total": 70.3,
                                                  "succ_total": 82.2, "mean": 70.33})
            r = run(self.write(folder, with_ceiling))
            self.assertEqual(r.stdout.splitlines()[2],
                             "Ceiling (a supervised classifier that has seen OOD videos): "
                             "OOD 58.5 / Fail 70.3 / Succ 82.2 % (mean 70.3).")

    def test_refuses_a_missing_file_and_another_kind_of_file(self):
        with tempfile.TemporaryDirectory() as folder:
            missing = os.path.join(folder, "verdict.json")
            r = run(missing)
            self.assertEqual(r.returncode, 2)
            self.assertEqual(r.stdout, "")
            self.assertTrue(r.stderr.startswith(f"print_verdict.py: {missing}: [Errno 2]"),
                            r.stderr)
            r = run(self.write(folder, {"kind": "wmfc-accuracy"}))
            self.assertEqual(r.returncode, 2)
            self.assertEqual(r.stderr, f"print_verdict.py: {missing}: not a wmfc verdict file\n")


if __name__ == "__main__":
    unittest.main()

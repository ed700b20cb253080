"""scripts/wmfc_plotting.py: the per-pair thresholds of a band of `band_reference: pair`, by hand
(the three videos of the C++ test Bands.APerPairBandComparesEachPairWithTheCalibrationVideosThen:
trajectories {5, 1, 2}, {0, 4}, {3, 3, 6}, rank 2 of 3)."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import wmfc_plotting as wp  # noqa: E402


def bands(statistic, reference="pair", test="one_sided"):
    entry = {"k": 2, "eta": None}
    if test == "two_sided":
        entry.update({"k_low": 2, "eta_low": None})
    band = {"method": "conformal", "test": test, "statistic": statistic, "reference": reference,
            "trajectories": [[5.0, 1.0, 2.0], [0.0, 4.0], [3.0, 3.0, 6.0]],
            "thresholds": [{"quantile": 0.5, "conformal": entry, "empirical": entry}]}
    return {"format_version": 6, "models": {"success": {"metrics": {"frame_stats": band}}}}


class PairThresholds(unittest.TestCase):
    def test_the_order_statistic_of_each_pair(self):
        # `last`: pair 0 {0, 3, 5}, pair 1 {1, 3, 4}, pair 2 {2, 4, 6} (the second video has
        # ended at 4), pair 3 the same.
        etas = wp.pair_thresholds(bands("last"), "b.json", "success", "frame_stats", 0.5, 4)
        self.assertEqual(etas, [(3.0, None), (3.0, None), (4.0, None), (4.0, None)])
        # The extremes: the running maxima, pair 0 {0, 3, 5}, pair 1 {3, 4, 5}, pair 2 {4, 5, 6}.
        etas = wp.pair_thresholds(bands("extremes"), "b.json", "success", "frame_stats", 0.5, 3)
        self.assertEqual([e for e, _ in etas], [3.0, 4.0, 5.0])
        # Two-sided: the lower threshold is the k_low-th largest of the minima,
        # under `last` the same values: pair 0 {0, 3, 5} → 3.
        etas = wp.pair_thresholds(bands("last", test="two_sided"), "b.json", "success",
                                  "frame_stats", 0.5, 1)
        self.assertEqual(etas, [(3.0, 3.0)])

    def test_none_for_a_band_of_the_whole_trajectory_or_an_unrecorded_level(self):
        self.assertIsNone(wp.pair_thresholds(bands("last", "trajectory"), "b.json", "success",
                                             "frame_stats", 0.5, 3))
        self.assertIsNone(wp.pair_thresholds(bands("last"), "b.json", "success", "frame_stats",
                                             0.9, 3))

    def test_a_rank_beyond_the_videos_is_infinite(self):
        doc = bands("last")
        doc["models"]["success"]["metrics"]["frame_stats"]["thresholds"][0]["conformal"]["k"] = 4
        etas = wp.pair_thresholds(doc, "b.json", "success", "frame_stats", 0.5, 1)
        self.assertTrue(math.isinf(etas[0][0]))

    def test_names_the_file_of_a_band_without_trajectories(self):
        doc = bands("last")
        del doc["models"]["success"]["metrics"]["frame_stats"]["trajectories"]
        with self.assertRaises(wp.DataError) as e:
            wp.pair_thresholds(doc, "b.json", "success", "frame_stats", 0.5, 1)
        self.assertEqual(str(e.exception), "b.json: the per-pair band of 'frame_stats' (success "
                                           "model) has no trajectories")


if __name__ == "__main__":
    unittest.main()

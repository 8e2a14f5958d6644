"""range_estimators.nearest_cluster: the same cases as post_test's NearestRadarCluster
tests, so the Python mirror the documented figures come from agrees with the engine; and
the regions it scores a daemon's predictions on."""
import json
import os
from contextlib import redirect_stdout
from io import StringIO
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from potamoi_ref.data import rle_encode  # noqa: E402
from range_estimators import main, nearest_cluster, predicted_regions  # noqa: E402


class NearestClusterTest(unittest.TestCase):
    def test_target_in_front_of_the_shore(self):
        self.assertAlmostEqual(nearest_cluster([55, 8.8, 44, 9.1, 45, 9.0, 46, 50, 60]), 9.0)

    def test_median_of_an_even_cluster(self):
        self.assertAlmostEqual(nearest_cluster([11.2, 10, 11, 10.5]), 10.75)

    def test_lone_returns_skipped_unless_nothing_agrees(self):
        self.assertAlmostEqual(nearest_cluster([3, 20, 20.4, 20.8]), 20.4)
        self.assertAlmostEqual(nearest_cluster([40, 5, 20]), 5)

    def test_gap_grows_with_range(self):
        self.assertAlmostEqual(nearest_cluster([10, 11.6, 20, 20.5]), 20.25)
        self.assertAlmostEqual(nearest_cluster([100, 104, 150, 151]), 102)


class PredictedRegionsTest(unittest.TestCase):
    """One frame: a target at 64 m whose predicted mask covers two returns from behind it
    (98, 99 m) and none of its own (64, 64.5, 65 m), as the demo's far column."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        root = self.root = self.tmp.name
        for d in ("annotations", "radar", "splits"):
            os.makedirs(os.path.join(root, d))
        mask = np.zeros((20, 30), np.uint8)
        mask[0:2, 0:10] = 1
        with open(os.path.join(root, "annotations", "s0.json"), "w") as f:
            json.dump({"frame": "f0", "mask": rle_encode(mask),
                       "objects": [{"instance": 1, "distance_m": 64.0}],
                       "targets": [{"instance": 1, "box": [0, 0, 10, 10]}]}, f)
        with open(os.path.join(root, "radar", "f0.csv"), "w") as f:
            f.write("u,v,range\n1.5,0.5,98\n2.5,1.5,99\n3.5,4.5,64\n4.5,5.5,64.5\n5.5,3.5,65\n"
                    "25,15,10\n")
        with open(os.path.join(root, "splits", "test.txt"), "w") as f:
            f.write("s0\n")
        self.prediction = {"id": "s0", "mask": rle_encode(mask), "targets": [
            {"box": [0.5, 0, 10, 10], "score": 0.9, "range_m": 98.5, "radar_point_count": 2},
            {"box": [20, 10, 30, 20], "score": 0.95, "range_m": 10, "radar_point_count": 1},
            {"box": [0, 0, 10, 10], "score": 0.1, "range_m": 1, "radar_point_count": 1}]}

    def tearDown(self):
        self.tmp.cleanup()

    def test_the_best_matching_box_and_its_regions(self):
        (distance, regions), = predicted_regions(self.root, "s0", self.prediction, 0.25)
        self.assertEqual(distance, 64.0)
        self.assertEqual(sorted(regions["mask"]), [98, 99])
        self.assertEqual(sorted(regions["box"]), [64, 64.5, 65, 98, 99])
        self.assertEqual(sorted(regions["mask else box"]), [98, 99])
        self.assertEqual(list(regions["reported"]), [98.5])
        self.assertAlmostEqual(nearest_cluster(regions["box"]), 64.5)

    def test_no_box_above_the_score_finds_nothing(self):
        self.assertEqual(list(predicted_regions(self.root, "s0", self.prediction, 0.99)), [])

    def test_report_from_a_predictions_file(self):
        path = os.path.join(self.root, "predictions.jsonl")
        with open(path, "w") as f:
            f.write(json.dumps(self.prediction) + "\n")
        out = StringIO()
        with redirect_stdout(out):
            main(["--data", self.root, "--split", "test", "--predictions", path])
        rows = {tuple(line.split()[:2]): line.split() for line in out.getvalue().splitlines()}
        self.assertEqual(rows["box", "nearest"][3], "1")  # targets
        self.assertEqual(rows["box", "nearest"][4], "0.50")  # |64.5 - 64|
        self.assertEqual(rows["mask", "nearest"][4], "34.50")
        self.assertIn("1 ground-truth targets found", out.getvalue())


if __name__ == "__main__":
    unittest.main()

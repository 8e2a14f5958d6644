"""radar_filter_oracle: which radar answers contradict a query's radar filters, and the
penalty on their scores."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from potamoi_ref import data as D  # noqa: E402
from radar_filter_oracle import apply_oracle, passes  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


class PassesTest(unittest.TestCase):
    def test_distance_with_slack(self):
        q = {"max_distance_m": 30}
        self.assertTrue(passes(q, {"range_m": 32.9}, slack=0.1))
        self.assertFalse(passes(q, {"range_m": 33.1}, slack=0.1))
        self.assertFalse(passes({"min_distance_m": 50}, {"range_m": 44.9}, slack=0.1))
        self.assertTrue(passes({"min_distance_m": 50}, {"range_m": 45.1}, slack=0.1))

    def test_motion_from_radial_velocity(self):
        self.assertTrue(passes({"motion": "approaching"}, {"range_m": 10, "radial_velocity_mps": -1.0}, 0))
        self.assertFalse(passes({"motion": "approaching"}, {"range_m": 10, "radial_velocity_mps": 0.1}, 0))
        self.assertFalse(passes({"motion": "moving_away"}, {"range_m": 10, "radial_velocity_mps": -1.0}, 0))
        self.assertTrue(passes({"motion": "stationary"}, {"range_m": 10, "radial_velocity_mps": 0.2}, 0))
        self.assertFalse(passes({"motion": "stationary"}, {"range_m": 10, "radial_velocity_mps": 0.5}, 0))
        # Crossing cannot be told from one radial velocity: never a contradiction.
        self.assertTrue(passes({"motion": "crossing"}, {"range_m": 10, "radial_velocity_mps": 0.0}, 0))

    def test_no_radar_answer_or_no_filter_passes(self):
        self.assertTrue(passes({"max_distance_m": 5, "motion": "approaching"}, {}, 0))
        self.assertTrue(passes({"category": "boat"}, {"range_m": 500, "radial_velocity_mps": 3}, 0))


class ApplyOracleTest(unittest.TestCase):
    def test_penalises_only_contradicting_boxes(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp, n_train=2, n_val=0)
            sid = D.read_split(tmp, "train")[0]
            path = os.path.join(tmp, "annotations", sid + ".json")
            with open(path) as f:
                ann = json.load(f)
            ann["query"] = {"category": "boat", "max_distance_m": 30}
            with open(path, "w") as f:
                json.dump(ann, f)
            rec = {"id": sid, "mask": None, "targets": [
                {"box": [0, 0, 4, 4], "score": 0.8, "range_m": 20.0},
                {"box": [4, 4, 8, 8], "score": 0.6, "range_m": 80.0},
                {"box": [8, 8, 9, 9], "score": 0.4}]}
            out, penalised = apply_oracle({sid: rec}, tmp, [sid], penalty=0.1, slack=0.1)
            self.assertEqual(penalised, 1)
            self.assertEqual([t["score"] for t in out[sid]["targets"]], [0.8, 0.6 * 0.1, 0.4])
            self.assertEqual(rec["targets"][1]["score"], 0.6)  # the input is not changed


if __name__ == "__main__":
    unittest.main()

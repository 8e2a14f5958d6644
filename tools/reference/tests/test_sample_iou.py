"""sample_iou: per-prompt foreground IoU and its buckets by mask area and target count."""
import json
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
import sample_iou  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


class SampleIouTest(unittest.TestCase):
    def test_buckets(self):
        ious = np.array([1.0, 0.5, 0.0, 0.0])
        areas = np.array([8000, 50, 50, 500])
        counts = np.array([1, 1, 2, 4])
        r = sample_iou.summarize(ious, areas, counts)
        self.assertAlmostEqual(r["mean_iou"], 37.5)
        self.assertAlmostEqual(r["iou_zero"], 50.0)
        self.assertAlmostEqual(r["iou_ge_50"], 50.0)
        self.assertEqual(r["by_area"]["[0, 100) px"], {"samples": 2, "mean_iou": 25.0})
        self.assertEqual(r["by_area"][">= 6400 px"], {"samples": 1, "mean_iou": 100.0})
        self.assertIsNone(r["by_area"]["[1600, 6400) px"]["mean_iou"])
        self.assertEqual(r["by_targets"]["1"], {"samples": 2, "mean_iou": 75.0})
        self.assertEqual(r["by_targets"][">= 3"], {"samples": 1, "mean_iou": 0.0})

    def test_perfect_and_missing_masks_on_a_dataset(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp, n_train=4, n_val=2)
            ids = D.read_split(tmp, "train")
            preds = []
            for k, sid in enumerate(ids):
                ann = D.read_annotation(tmp, sid)
                # Even samples perfect, odd ones without a mask (all background).
                preds.append(M.prediction_record(sid, [], [], D.union_mask_rle(ann) if k % 2 == 0 else None))
            path = os.path.join(tmp, "p.jsonl")
            M.write_predictions(path, preds)
            out = os.path.join(tmp, "r.json")
            sample_iou.main(["--data", tmp, "--split", "train", "--predictions", path, "--names", "m", "--json", out])
            with open(out) as f:
                r = json.load(f)["m"]
            self.assertEqual(r["samples"], len(ids))
            self.assertAlmostEqual(r["mean_iou"], 100 * len(ids[::2]) / len(ids))
            # The C++ client's and metrics.py's mean_sample_iou agree with it.
            res, _ = M.score_predictions(path, tmp, "train")
            self.assertAlmostEqual(100 * res["overall"]["mean_sample_iou"], r["mean_iou"])


if __name__ == "__main__":
    unittest.main()

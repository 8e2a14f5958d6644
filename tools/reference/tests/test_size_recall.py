"""size_recall: the size buckets, the score-free ceiling and the top-k match."""
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from potamoi_ref import data as D  # noqa: E402
from size_recall import size_recall  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


class SizeRecallTest(unittest.TestCase):
    def test_buckets_ceiling_and_top_k(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp, n_train=4, n_val=2)
            ids = D.read_split(tmp, "train")
            preds = {}
            for k, sid in enumerate(ids):
                gt = D.gt_boxes(D.read_annotation(tmp, sid))
                miss = [[0, 0, 2, 2]] * len(gt)
                # Even samples: the right boxes ranked first; odd: ranked below misses.
                order = ([(b, 0.9) for b in gt.tolist()] + [(b, 0.5) for b in miss] if k % 2 == 0
                         else [(b, 0.9) for b in miss] + [(b, 0.5) for b in gt.tolist()])
                preds[sid] = {"id": sid, "targets": [{"box": b, "score": s} for b, s in order]}
            r = size_recall(preds, tmp, "train")
            n = sum(len(D.gt_boxes(D.read_annotation(tmp, s))) for s in ids)
            self.assertEqual(r["all"]["targets"], n)
            self.assertEqual(sum(v["targets"] for k, v in r.items() if k != "all"), n)
            self.assertEqual(r["all"]["located"], 1.0)  # every target has some right box
            even = sum(len(D.gt_boxes(D.read_annotation(tmp, s))) for s in ids[::2])
            self.assertAlmostEqual(r["all"]["top_k"], even / n)
            self.assertEqual(size_recall({}, tmp, "train")["all"]["located"], 0.0)


if __name__ == "__main__":
    unittest.main()

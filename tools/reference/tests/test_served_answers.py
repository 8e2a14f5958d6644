"""served_answers: the answers a server gives at a score threshold, from a predictions file."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
import served_answers  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


class ServedAnswersTest(unittest.TestCase):
    def test_thresholds_cut_the_same_predictions(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp, n_train=6, n_val=2)
            ids = D.read_split(tmp, "train")
            n_gt, records = 0, []
            for k, sid in enumerate(ids):
                gt = D.gt_boxes(D.read_annotation(tmp, sid)).tolist()
                n_gt += len(gt)
                if k == 0:
                    continue  # no prediction: no box, its targets missed
                # Every target at 0.9, and one box on nothing at 0.2.
                boxes = gt + [[0.0, 0.0, 1.0, 1.0]]
                records.append(M.prediction_record(sid, boxes, [0.9] * len(gt) + [0.2], None))
            found = n_gt - len(D.gt_boxes(D.read_annotation(tmp, ids[0])))
            self.assertGreater(found, 0)
            path = os.path.join(tmp, "p.jsonl")
            M.write_predictions(path, records)
            out = os.path.join(tmp, "r.json")
            served_answers.main(["--data", tmp, "--split", "train", "--predictions", path,
                                 "--names", "m", "--thresholds", "0.1", "0.5", "0.95",
                                 "--json", out])
            with open(out) as f:
                r = json.load(f)["m"]
            wrong = len(ids) - 1
            self.assertAlmostEqual(r["0.1"]["precision"], 100 * found / (found + wrong))
            self.assertAlmostEqual(r["0.1"]["recall"], 100 * found / n_gt)
            self.assertAlmostEqual(r["0.1"]["no_answer"], 100 / len(ids))
            self.assertAlmostEqual(r["0.5"]["precision"], 100.0)
            self.assertAlmostEqual(r["0.5"]["recall"], 100 * found / n_gt)
            p, q = 1.0, found / n_gt
            self.assertAlmostEqual(r["0.5"]["f1"], 100 * 2 * p * q / (p + q))
            self.assertAlmostEqual(r["0.95"]["recall"], 0.0)
            self.assertAlmostEqual(r["0.95"]["no_answer"], 100.0)

            # The best F1: any threshold from 0.2 up to 0.9 keeps every target and no
            # false box; the grid's first such value is 0.20 (the false box scores 0.2,
            # so "above 0.20" drops it).
            served_answers.main(["--data", tmp, "--split", "train", "--predictions", path,
                                 "--names", "m", "--best", "--json", out])
            with open(out) as f:
                best = json.load(f)["m"]["best"]
            self.assertAlmostEqual(best["threshold"], 0.2)
            self.assertAlmostEqual(best["f1"], r["0.5"]["f1"])
            self.assertEqual(served_answers.main(["--data", tmp, "--split", "train",
                                                  "--predictions", path]), 2)


if __name__ == "__main__":
    unittest.main()

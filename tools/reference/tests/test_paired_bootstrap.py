"""paired_bootstrap: the same draws for both models, the figures on the whole split as
metrics.score_predictions gives them, and a sure difference told from none."""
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
import paired_bootstrap  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


class PairedBootstrapTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = cls.tmp.name
        write_tiny_dataset(cls.data, n_train=6, n_val=2)
        perfect, worse = [], []
        for k, sid in enumerate(D.read_split(cls.data, "train")):
            ann = D.read_annotation(cls.data, sid)
            gt = D.gt_boxes(ann).tolist()
            mask = D.union_mask_rle(ann)
            perfect.append(M.prediction_record(sid, gt, [0.9] * len(gt), mask))
            # Every other sample: a miss ranked above the right boxes, and no mask.
            boxes = [[0, 0, 2, 2]] + gt if k % 2 else gt
            scores = [0.95] + [0.5] * len(gt) if k % 2 else [0.9] * len(gt)
            worse.append(M.prediction_record(sid, boxes, scores, None if k % 2 else mask))
        cls.perfect = os.path.join(cls.data, "perfect.jsonl")
        cls.worse = os.path.join(cls.data, "worse.jsonl")
        M.write_predictions(cls.perfect, perfect)
        M.write_predictions(cls.worse, worse)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def run_cli(self, a, b, *extra):
        out = os.path.join(self.data, "boot.json")
        rc = paired_bootstrap.main(["--data", self.data, "--split", "train", "--predictions", a,
                                    "--predictions", b, "--resamples", "200", "--json", out, *extra])
        self.assertEqual(rc, 0)
        with open(out) as f:
            return json.load(f)["figures"]

    def test_a_worse_model_is_behind_in_every_draw(self):
        res = self.run_cli(self.perfect, self.worse)
        whole, _ = M.score_predictions(self.worse, self.data, "train")
        for k in ("ap50", "ap50_95", "miou"):
            self.assertAlmostEqual(res[k]["b"], whole["overall"][k], places=12)
            self.assertAlmostEqual(res[k]["a"], 1.0, places=12)
            self.assertLess(res[k]["diff"], 0)
            self.assertLessEqual(res[k]["diff_low"], res[k]["diff"])
            self.assertLessEqual(res[k]["diff_high"], 0)
            self.assertEqual(res[k]["b_ahead"], 0.0)

    def test_a_model_against_itself_differs_by_nothing(self):
        res = self.run_cli(self.worse, self.worse, "--seed", "5")
        for k in ("ap50", "ap50_95", "miou"):
            self.assertEqual((res[k]["diff"], res[k]["diff_low"], res[k]["diff_high"]), (0.0, 0.0, 0.0))
            self.assertEqual(res[k]["b_ahead"], 0.0)

    def test_refuses_other_than_two_files(self):
        self.assertEqual(paired_bootstrap.main(["--data", self.data, "--split", "train",
                                                "--predictions", self.perfect]), 2)
        self.assertEqual(paired_bootstrap.main(["--data", self.data, "--split", "train", "--predictions",
                                                self.perfect, "--predictions", self.worse,
                                                "--resamples", "0"]), 2)
        broken = os.path.join(self.data, "broken.jsonl")
        with open(broken, "w") as f:
            f.write("{not json\n")
        self.assertEqual(paired_bootstrap.main(["--data", self.data, "--split", "train", "--predictions",
                                                self.perfect, "--predictions", broken]), 1)


if __name__ == "__main__":
    unittest.main()

"""answer_errors: each kind of answer, the failed filter's order, and the command line on a
dataset without scene objects."""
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
import answer_errors  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


def obj(instance, x, category="boat", color="red", distance_m=20.0, **extra):
    return dict({"instance": instance, "category": category, "color": color, "size": "small",
                 "image_region": "center", "motion": "stationary", "distance_m": distance_m,
                 "speed_mps": 0.0, "box": [x, 100.0, x + 40.0, 140.0]}, **extra)


class ClassifyTest(unittest.TestCase):
    def test_every_kind(self):
        # Nine targets (so the nine best boxes count), five other objects.
        targets = [{"instance": i, "box": [50.0 * i, 10.0, 50.0 * i + 40.0, 50.0]} for i in range(9)]
        others = [obj(20, 0.0, category="ship"), obj(21, 60.0, color="white"),
                  obj(22, 120.0, distance_m=50.0), obj(23, 180.0), obj(24, 240.0)]
        ann = {"targets": targets, "objects": others,
               "query": {"category": "boat", "color": "red", "max_distance_m": 30, "count": 9}}
        answers = [
            [0.0, 10.0, 40.0, 50.0],      # target 0: right
            [1.0, 10.0, 41.0, 50.0],      # target 0 again: duplicate
            [0.0, 100.0, 40.0, 140.0],    # a ship: wrong category
            [60.0, 100.0, 100.0, 140.0],  # white: wrong color
            [120.0, 100.0, 160.0, 140.0],  # 50 m: wrong distance
            [180.0, 100.0, 220.0, 140.0],  # passes every filter: ranking
            [50.0, 10.0, 68.0, 50.0],     # 45 % of target 1 (40 px): poor box 32-64
            [250.0, 100.0, 300.0, 160.0],  # a third of object 24: other poor
            [600.0, 300.0, 610.0, 310.0],  # nothing
        ]
        preds = [{"box": b, "score": 1.0 - 0.05 * i} for i, b in enumerate(answers)]
        kinds = answer_errors.classify_sample(ann, list(reversed(preds)))  # sorted by score inside
        self.assertEqual(kinds, ["right", "duplicate", "wrong category", "wrong color",
                                 "wrong distance", "wrong ranking", "poor box 32-64 px",
                                 "other poor", "nothing"])
        # Only the k best boxes count: a tenth one is not classified.
        extra = preds + [{"box": [0.0, 10.0, 40.0, 50.0], "score": 0.01}]
        self.assertEqual(len(answer_errors.classify_sample(ann, extra)), 9)
        self.assertEqual(answer_errors.classify_sample(ann, []), [])

    def test_failed_filter_order_and_comparisons(self):
        q = {"category": "boat", "size": "large", "motion": "approaching", "min_speed_mps": 2.0,
             "min_distance_m": 10.0}
        o = obj(1, 0.0, size="large", motion="approaching", speed_mps=2.0, distance_m=10.0)
        self.assertEqual(answer_errors.failed_filter(q, o), "speed")  # "faster than": > only
        o["speed_mps"] = 2.5
        self.assertEqual(answer_errors.failed_filter(q, o), "distance")  # "farther than": > only
        o["distance_m"] = 10.5
        self.assertEqual(answer_errors.failed_filter(q, o), "ranking")
        o["category"], o["motion"] = "ship", "stationary"
        self.assertEqual(answer_errors.failed_filter(q, o), "category")  # the first that fails
        self.assertEqual(answer_errors.failed_filter(None, o), "ranking")


class CommandLineTest(unittest.TestCase):
    def test_counts_without_scene_objects(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp, n_train=4, n_val=2)
            ids = D.read_split(tmp, "train")
            records = []
            for k, sid in enumerate(ids):
                gt = D.gt_boxes(D.read_annotation(tmp, sid)).tolist()
                # Even samples: right boxes; odd: boxes on nothing, ranked first.
                boxes = gt if k % 2 == 0 else [[0, 0, 2, 2]] * len(gt) + gt
                records.append(M.prediction_record(sid, boxes, [0.9 - 0.01 * i for i in range(len(boxes))], None))
            pred_path = os.path.join(tmp, "p.jsonl")
            M.write_predictions(pred_path, records)
            out = os.path.join(tmp, "errors.json")
            self.assertEqual(answer_errors.main(["--data", tmp, "--split", "train", "--predictions",
                                                 pred_path, "--names", "m", "--json", out]), 0)
            with open(out) as f:
                res = json.load(f)["m"]
            n_gt = lambda s: len(D.gt_boxes(D.read_annotation(tmp, s)))  # noqa: E731
            self.assertEqual(set(res), set(answer_errors.KINDS))
            self.assertEqual(res["right"], sum(n_gt(s) for s in ids[::2]))
            self.assertEqual(res["nothing"], sum(n_gt(s) for s in ids[1::2]))
            self.assertEqual(sum(res.values()), sum(n_gt(s) for s in ids))


if __name__ == "__main__":
    unittest.main()

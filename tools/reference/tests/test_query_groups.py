"""query_groups: the radar-dependent / camera-only / colour / size split of the queries and the per-group
located, top_k and selected shares."""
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
import query_groups  # noqa: E402
from test_data import write_tiny_dataset  # noqa: E402


class QueryGroupsTest(unittest.TestCase):
    def test_groups_and_selection(self):
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp, n_train=4, n_val=2)
            ids = D.read_split(tmp, "train")
            preds = []
            for k, sid in enumerate(ids):
                path = os.path.join(tmp, "annotations", sid + ".json")
                with open(path) as f:
                    ann = json.load(f)
                # Odd samples filter by distance and get their right boxes ranked below
                # misses: located but not selected. Even ones are camera-only and right,
                # and name a colour ("the red boat on the left").
                ann["query"] = ({"category": "boat", "max_distance_m": 30, "size": "large"} if k % 2
                                else {"category": "boat", "color": "red"})
                with open(path, "w") as f:
                    json.dump(ann, f)
                gt = D.gt_boxes(ann).tolist()
                miss = [[0, 0, 2, 2]] * len(gt)
                order = ([(b, 0.9) for b in miss] + [(b, 0.5) for b in gt] if k % 2
                         else [(b, 0.9) for b in gt])
                preds.append(M.prediction_record(sid, [b for b, _ in order], [s for _, s in order], None))
            pred_path = os.path.join(tmp, "p.jsonl")
            M.write_predictions(pred_path, preds)
            out = os.path.join(tmp, "groups.json")
            query_groups.main(["--data", tmp, "--split", "train", "--predictions", pred_path,
                               "--names", "m", "--json", out])
            with open(out) as f:
                res = json.load(f)["m"]
            self.assertEqual(res["radar_dependent"]["samples"], len(ids[1::2]))
            self.assertEqual(res["distance"]["samples"], len(ids[1::2]))
            self.assertEqual(res["motion"]["samples"], 0)
            self.assertEqual(res["camera_only"]["samples"], len(ids[::2]))
            self.assertEqual(res["color"]["samples"], len(ids[::2]))
            self.assertEqual(res["color"]["selected"], 1.0)
            self.assertEqual(res["size"]["samples"], len(ids[1::2]))
            self.assertEqual(res["size"]["selected"], 0.0)
            self.assertEqual(res["radar_dependent"]["located"], 1.0)
            self.assertEqual(res["radar_dependent"]["top_k"], 0.0)
            self.assertEqual(res["radar_dependent"]["selected"], 0.0)
            self.assertEqual(res["camera_only"]["selected"], 1.0)
            self.assertIsNone(res["motion"]["selected"])  # no samples, no share


if __name__ == "__main__":
    unittest.main()

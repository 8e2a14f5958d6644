"""COCO-style AP/AR and confusion-matrix mIoU on hand-computed cases; predictions files."""
import json
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import numpy as np  # noqa: E402

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402

GT = [0.0, 0.0, 10.0, 10.0]


class APTest(unittest.TestCase):
    def test_thresholds(self):
        self.assertEqual(len(M.IOU_THRS), 10)
        self.assertEqual(len(M.REC_THRS), 101)

    def test_perfect(self):
        r = M.rec_metrics([([GT], [0.9], [GT]), ([[5, 5, 9, 9]], [0.3], [[5, 5, 9, 9]])])
        for k in ("ap50", "ap50_95", "ar50_95"):
            self.assertAlmostEqual(r[k], 1.0, places=9)

    def test_two_samples_with_false_positive(self):
        # Pooled by score: 0.95 FP (B), 0.9 TP (A, IoU 1), 0.8 (B, IoU 0.62): TP for t <= 0.6.
        # t <= 0.6 (3 thresholds): precision envelope 2/3 at every recall point, recall 1.
        # t >= 0.65 (7): FP, TP, FP -> envelope 0.5 up to recall 0.5 (51 points), recall 0.5.
        a = ([GT], [0.9], [GT])
        b = ([[50, 50, 60, 60], [0, 0, 10, 6.2]], [0.95, 0.8], [GT])
        r = M.rec_metrics([a, b])
        self.assertAlmostEqual(r["ap50"], 2 / 3, places=6)
        ap_hi = 51 * 0.5 / 101
        self.assertAlmostEqual(r["ap50_95"], (3 * 2 / 3 + 7 * ap_hi) / 10, places=6)
        self.assertAlmostEqual(r["ar50_95"], (3 * 1 + 7 * 0.5) / 10, places=9)
        self.assertAlmostEqual(r["ap75"], ap_hi, places=6)

    def test_two_gts_one_sample_each_gt_matched_once(self):
        # d1 -> GT1 (IoU 1), d2 overlaps GT1 only (IoU 9/11) but GT1 is taken -> FP, d3 -> GT2.
        # TP, FP, TP: envelope 1 up to recall 0.5 (51 points) then 2/3 (50 points).
        g = [GT, [20.0, 0.0, 30.0, 10.0]]
        d = [GT, [1.0, 0.0, 11.0, 10.0], [20.0, 0.0, 30.0, 10.0]]
        r = M.rec_metrics([(d, [0.9, 0.8, 0.7], g)])
        expect = (51 * 1.0 + 50 * 2 / 3) / 101
        self.assertAlmostEqual(r["ap50"], expect, places=6)
        self.assertAlmostEqual(r["ap50_95"], expect, places=6)
        self.assertAlmostEqual(r["ar50_95"], 1.0, places=9)

    def test_greedy_takes_best_iou_gt(self):
        # One detection overlapping two GTs picks the higher-IoU one (GT2, IoU 0.8 vs 0.0...).
        g = [[0.0, 0.0, 10.0, 10.0], [2.0, 0.0, 12.0, 10.0]]
        e = M.evaluate_sample([[2.0, 0.0, 12.0, 10.0]], [0.5], g)
        self.assertTrue(e["matched"].all())
        self.assertEqual(e["gt_matched"][0].tolist(), [False, True])  # at IoU 0.5
        ious = M.box_iou_matrix([[2.0, 0.0, 12.0, 10.0]], g)
        self.assertAlmostEqual(ious[0, 0], 80 / 120)
        # At t = 0.7 only GT2 qualifies; with a second detection on GT1 both match.
        r = M.rec_metrics([([[2.0, 0.0, 12.0, 10.0], [0.0, 0.0, 10.0, 10.0]], [0.9, 0.8], g)])
        self.assertAlmostEqual(r["ap50_95"], 1.0, places=9)

    def test_gt_matched_is_one_to_one(self):
        # Both detections overlap GT1 best; the second is left GT2 only where it still
        # reaches the threshold (IoU 0.54: matched at t = 0.5, not at t = 0.7).
        g = [[0.0, 0.0, 10.0, 10.0], [4.0, 0.0, 14.0, 10.0]]
        d = [[0.0, 0.0, 10.0, 10.0], [1.0, 0.0, 11.0, 10.0]]
        e = M.evaluate_sample(d, [0.9, 0.8], g, iou_thrs=(0.5, 0.7))
        self.assertEqual(e["gt_matched"].tolist(), [[True, True], [True, False]])
        self.assertEqual(e["matched"].tolist(), [[True, True], [True, False]])
        self.assertEqual(M.evaluate_sample([], [], g)["gt_matched"].shape, (10, 2))

    def test_max_dets_and_ordering(self):
        # 101 detections: the lowest-scored (the only TP) is cut by maxDets 100.
        d = [[50, 50, 60, 60]] * 100 + [GT]
        s = [0.9] * 100 + [0.1]
        r = M.rec_metrics([(d, s, [GT])])
        self.assertEqual(r["ar50_95"], 0.0)
        self.assertEqual(r["ap50"], 0.0)

    def test_no_gt(self):
        r = M.rec_metrics([([GT], [0.5], [])])
        self.assertIsNone(r["ap50"])
        self.assertIsNone(r["ar50_95"])
        # A sample without GT still adds false positives to the pool.
        r = M.rec_metrics([([GT], [0.5], []), ([GT], [0.4], [GT])])
        self.assertAlmostEqual(r["ap50"], 0.5, places=6)
        # ...but only when its detections outrank the true positive.
        r = M.rec_metrics([([GT], [0.3], []), ([GT], [0.4], [GT])])
        self.assertAlmostEqual(r["ap50"], 1.0, places=6)


class MIoUTest(unittest.TestCase):
    def test_hand_confusion(self):
        cm = M.confusion(np.array([[1, 0], [0, 0]]), np.array([[1, 1], [0, 0]]))
        self.assertEqual(cm.tolist(), [[2, 1], [0, 1]])
        cm = cm + M.confusion(np.array([[0, 0], [1, 1]]), np.array([[0, 0], [0, 1]]))
        self.assertEqual(cm.tolist(), [[4, 1], [1, 2]])
        r = M.miou_from_confusion(cm)
        self.assertAlmostEqual(r["iou_foreground"], 2 / 4)
        self.assertAlmostEqual(r["iou_background"], 4 / 6)
        self.assertAlmostEqual(r["miou"], (0.5 + 4 / 6) / 2)

    def test_empty_foreground_class(self):
        r = M.miou_from_confusion(np.array([[4, 0], [0, 0]]))
        self.assertEqual(r["miou"], 1.0)
        self.assertIsNone(r["iou_foreground"])

    def test_mean_sample_iou_weighs_samples_alike(self):
        cms = [M.confusion(np.ones((2, 2)), np.ones((2, 2))),            # 1
               M.confusion(np.array([[1, 1], [0, 0]]), np.array([[1, 0], [0, 0]])),  # 0.5
               M.confusion(np.zeros((2, 2)), np.zeros((2, 2))),          # nothing, none: 1
               M.confusion(np.zeros((2, 2)), np.array([[0, 1], [0, 0]]))]  # a false pixel: 0
        self.assertAlmostEqual(M.mean_sample_iou(cms), 2.5 / 4)
        self.assertIsNone(M.mean_sample_iou([]))


def write_tiny_gt(root, samples):
    """Writes just the files the scorer reads: dataset.json, splits, annotations."""
    os.makedirs(os.path.join(root, "annotations"))
    os.makedirs(os.path.join(root, "splits"))
    with open(os.path.join(root, "dataset.json"), "w") as f:
        json.dump({"format": "watervg-1"}, f)
    for s in samples:
        with open(os.path.join(root, "annotations", s["id"] + ".json"), "w") as f:
            json.dump(s, f)
    with open(os.path.join(root, "splits", "val.txt"), "w") as f:
        f.write("\n".join(sorted(s["id"] for s in samples)) + "\n")


class ScorePredictionsTest(unittest.TestCase):
    def test_file_round_trip_and_groups(self):
        h, w = 4, 6
        m1 = np.zeros((h, w), np.uint8)
        m1[0:2, 0:3] = 1
        m2 = np.zeros((h, w), np.uint8)
        m2[2:4, 3:6] = 1
        s1 = {"id": "a", "frame": "f0", "split": "val", "prompt": "the boat", "image_size": [h, w],
              "sentence_pattern": "question", "query_type": "number", "waterway": "canal",
              "targets": [{"instance": 1, "category": "boat", "box": [0, 0, 3, 2], "mask": D.rle_encode(m1)}],
              "mask": D.rle_encode(m1)}
        s2 = dict(s1, id="b", sentence_pattern="exclamation",
                  targets=[{"instance": 2, "category": "buoy", "box": [3, 2, 6, 4], "mask": D.rle_encode(m2)}],
                  mask={"size": [h, w], "counts": D.rle_encode(m2, compressed=False)["counts"]})
        with tempfile.TemporaryDirectory() as root:
            write_tiny_gt(root, [s1, s2])
            pm = np.zeros((h, w), np.uint8)
            pm[0:2, 0:2] = 1  # 4 of 6 fg pixels of a; nothing for b
            recs = [M.prediction_record("a", [[0, 0, 3, 2]], [0.8], D.rle_encode(pm)),
                    M.prediction_record("b", [], [], None)]
            path = os.path.join(root, "pred.jsonl")
            M.write_predictions(path, recs)
            with open(path) as f:
                self.assertEqual([json.loads(ln)["id"] for ln in f], ["a", "b"])
            res, warns = M.score_predictions(path, root, "val")
            self.assertEqual(warns, [])
            o = res["overall"]
            self.assertEqual(o["samples"], 2)
            # a: TP; b: GT missed -> recall 0.5, precision 1 up to it -> 51 / 101.
            self.assertAlmostEqual(o["ap50"], 51 / 101, places=6)
            self.assertAlmostEqual(o["ar50_95"], 0.5)
            # Pixels: 48 total, fg gt 12, pred 4 (all inside a's gt): tp 4, fn 8, fp 0, tn 36.
            self.assertAlmostEqual(o["iou_foreground"], 4 / 12)
            self.assertAlmostEqual(o["iou_background"], 36 / 44)
            q = res["sentence_pattern"]["question"]
            self.assertEqual(q["samples"], 1)
            self.assertAlmostEqual(q["ap50"], 1.0, places=6)
            self.assertEqual(res["sentence_pattern"]["exclamation"]["ap50"], 0.0)
            self.assertEqual(list(res["sentence_pattern"]), ["question", "exclamation"])  # present, enum order
            self.assertEqual(o["ground_truth"], 2)
            self.assertEqual(o["detections"], 1)
            self.assertEqual(o["confusion"], [[36, 0], [8, 4]])
            self.assertEqual(len(o["ap_per_iou"]), 10)
            j = json.loads(M.to_json(res))
            self.assertEqual(j["missing_predictions"], 0)
            self.assertIn("sentence pattern", M.format_tables(res))
            # A missing sample is a warning (or an error with strict).
            M.write_predictions(path, recs[:1])
            res2, warns = M.score_predictions(path, root, "val")
            self.assertEqual(len(warns), 1)
            self.assertEqual(res2["missing_predictions"], 1)
            self.assertAlmostEqual(res2["overall"]["ap50"], o["ap50"], places=9)
            with self.assertRaises(ValueError):
                M.score_predictions(path, root, "val", strict=True)
            # Predictions for unknown ids are ignored and counted (as the C++ client does).
            with open(path, "a") as f:
                f.write(json.dumps({"id": "zzz", "targets": []}) + "\n")
            res3, warns = M.score_predictions(path, root, "val")
            self.assertEqual(res3["extra_predictions"], 1)
            self.assertAlmostEqual(res3["overall"]["ap50"], o["ap50"], places=9)
            # Malformed records name the line.
            with open(path, "a") as f:
                f.write(json.dumps({"id": "q", "targets": [{"box": [1, 2, 3], "score": 1}]}) + "\n")
            with self.assertRaisesRegex(ValueError, "pred.jsonl:3: targets\\[0\\].box"):
                M.read_predictions(path)
            # So is a box with a negative side (the C++ reader's rule).
            M.write_predictions(path, [M.prediction_record("a", [[5, 2, 3, 4]], [0.5], None)])
            with self.assertRaisesRegex(ValueError, "x1 <= x2"):
                M.read_predictions(path)
            # A mask of the wrong size is an error.
            bad = [M.prediction_record("a", [], [], D.rle_encode(np.zeros((2, 2), np.uint8)))]
            M.write_predictions(path, bad)
            with self.assertRaisesRegex(ValueError, "sample 'a'"):
                M.score_predictions(path, root, "val")


class EvaluateCliTest(unittest.TestCase):
    def test_decode_flags_with_predictions_are_refused(self):
        # They were parsed and silently ignored: a --conf sweep over a file printed the
        # same figures every time.
        from potamoi_ref import evaluate as E
        base = ["--predictions", "p.jsonl", "--data", "nowhere"]
        for extra in (["--conf", "0.25"], ["--iou", "0.5"], ["--max-det", "10"], ["--batch", "2"]):
            args = E.build_parser().parse_args(base + extra)
            with self.assertRaisesRegex(ValueError, extra[0]):
                E.run(args)
            self.assertEqual(E.main(base + extra), 1)


if __name__ == "__main__":
    unittest.main()

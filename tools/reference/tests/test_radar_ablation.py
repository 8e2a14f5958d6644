"""radar_ablation.py: the no-radar copy of a dataset and the prompt-by-prompt comparison."""
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

import radar_ablation as RA  # noqa: E402
from potamoi_ref import data as D  # noqa: E402

from test_data import write_tiny_dataset  # noqa: E402


def record(sid, boxes_scores, mask):
    return {"id": sid, "targets": [{"box": b, "score": s} for b, s in boxes_scores],
            "mask": D.rle_encode(mask)}


class StripTest(unittest.TestCase):
    def test_copy_keeps_everything_but_the_points(self):
        with tempfile.TemporaryDirectory() as tmp:
            src, out = os.path.join(tmp, "ds"), os.path.join(tmp, "ds-noradar")
            write_tiny_dataset(src)
            n = RA.strip_radar(src, out)
            frames = sorted(os.listdir(os.path.join(src, "radar")))
            self.assertEqual(n, len(frames))
            for name in frames:
                full = D.read_radar_csv(os.path.join(src, "radar", name))
                empty = D.read_radar_csv(os.path.join(out, "radar", name))
                self.assertGreater(len(full["range"]), 0)
                self.assertEqual(set(empty), set(full))  # same columns, no rows
                self.assertEqual(len(empty["range"]), 0)
            for sid in D.read_split(out, "train"):
                self.assertEqual(D.read_annotation(out, sid), D.read_annotation(src, sid))
            self.assertEqual(RA.strip_radar(src, out), n)  # rerunning over a copy is fine
            with self.assertRaises(FileNotFoundError):
                RA.strip_radar(os.path.join(tmp, "nothing"), os.path.join(tmp, "x"))


class CompareTest(unittest.TestCase):
    def test_counts_what_moved(self):
        m = np.zeros((4, 6), np.uint8)
        m[1:3, 1:4] = 1
        m2 = m.copy()
        m2[0, 0] = 1
        box_a, box_b = [1.0, 1.0, 4.0, 3.0], [2.0, 1.0, 5.0, 3.0]
        a = {"p0": record("p0", [(box_a, 0.9), (box_b, 0.5)], m),
             "p1": record("p1", [(box_a, 0.8)], m),
             "p2": record("p2", [], m)}
        b = {"p0": record("p0", [([1.2, 1.0, 4.0, 3.0], 0.7), (box_b, 0.6)], m),  # top box within 0.5 px
             "p1": record("p1", [(box_b, 0.8)], m2),                               # top box moved
             "p2": record("p2", [], m)}
        r = RA.compare(a, b)
        self.assertEqual(r["prompts"], 3)
        self.assertEqual(r["top_box_same"], 1)
        self.assertEqual(r["no_box_either"], 1)
        self.assertEqual(r["score_diff"]["boxes"], 2)
        self.assertAlmostEqual(r["score_diff"]["max"], 0.2)
        self.assertEqual(r["masks_changed"], 1)
        self.assertEqual(r["mask_pixels_changed"]["max"], 1)
        self.assertIn("top box the same (within 0.5 px) in 1", RA.format_comparison(r))
        with self.assertRaisesRegex(ValueError, "missing"):
            RA.compare(a, {"p0": b["p0"]})


class MagnitudesTest(unittest.TestCase):
    def test_the_paper_arw_passes_on_less_than_the_scaled_one(self):
        import torch

        from potamoi_ref.config import load_config, validate_config
        from potamoi_ref.model import Potamoi
        from potamoi_ref.tokenizer import Tokenizer, train_sentencepiece
        torch.manual_seed(0)
        with tempfile.TemporaryDirectory() as tmp:
            write_tiny_dataset(tmp)
            prompts = [D.read_annotation(tmp, i)["prompt"] for i in D.read_split(tmp, "train")]
            tok = Tokenizer(train_sentencepiece(prompts * 10, 60), load_config("tiny")["max_tokens"])
            ratios = {}
            for weights in ("softmax", "scaled_softmax"):
                cfg = load_config("tiny")
                cfg["input_size"] = [64, 64]
                cfg["radar_encoder"]["arw_channel_weights"] = weights
                torch.manual_seed(0)
                got = RA.arw_magnitudes(Potamoi(validate_config(cfg)), tok, tmp, "train", 2)
                self.assertEqual(len(got), 3)
                for arw, img in got.values():
                    self.assertTrue(np.isfinite(arw) and arw > 0 and img > 0)
                ratios[weights] = max(arw / img for arw, img in got.values())
            self.assertLess(ratios["softmax"] * 10, ratios["scaled_softmax"])
            cfg = load_config("tiny")
            cfg["input_size"], cfg["vision_only"] = [64, 64], True
            with self.assertRaisesRegex(ValueError, "vision-only"):
                RA.arw_magnitudes(Potamoi(validate_config(cfg)), tok, tmp, "train", 2)


if __name__ == "__main__":
    unittest.main()

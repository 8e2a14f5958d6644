"""answer_parity: two implementations' answers compared prompt by prompt."""
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
import answer_parity  # noqa: E402


def mask_rle(pixels_on):
    m = np.zeros((4, 6), np.uint8)
    m.flat[:pixels_on] = 1
    return D.rle_encode(m)


class AnswerParityTest(unittest.TestCase):
    def test_reports_masks_boxes_and_counts(self):
        ref = {"a": {"targets": [{"box": [1, 2, 3, 4], "score": 0.9}, {"box": [0, 0, 2, 2], "score": 0.1}],
                     "mask": mask_rle(5)},
               "b": {"targets": [{"box": [5, 5, 9, 9], "score": 0.5}], "mask": mask_rle(3)}}
        cxx = {"a": {"targets": [{"box": [0, 0, 2, 2], "score": 0.1},  # another order
                                 {"box": [1, 2, 3.001, 4], "score": 0.9}],
                     "mask": mask_rle(5)},
               "b": {"targets": [{"box": [5, 5, 9, 9], "score": 0.5}, {"box": [1, 1, 2, 2], "score": 0.01}],
                     "mask": mask_rle(4)},
               "c": {"targets": [], "mask": None}}  # not in the reference: ignored
        with tempfile.TemporaryDirectory() as tmp:
            paths = []
            for name, preds in (("ref", ref), ("cxx", cxx)):
                paths.append(os.path.join(tmp, name + ".jsonl"))
                M.write_predictions(paths[-1], [M.prediction_record(i, [t["box"] for t in r["targets"]],
                                                                    [t["score"] for t in r["targets"]], r["mask"])
                                                for i, r in preds.items()])
            r = answer_parity.main(["--reference", paths[0], "--candidate", paths[1]])
        self.assertEqual(r["prompts"], 2)
        self.assertEqual(r["masks_identical"], 1)
        self.assertEqual(r["mask_pixel_diffs"], [1])
        self.assertEqual(r["box_count_differs"], 1)
        self.assertEqual(r["boxes"], 3)
        self.assertAlmostEqual(r["max_box_diff_px"], 0.001, places=6)

    def test_a_missing_mask_is_all_background(self):
        r = answer_parity.answer_parity({"x": {"targets": [], "mask": mask_rle(3)},
                                         "y": {"targets": [], "mask": None}},
                                        {"x": {"targets": [], "mask": None},
                                         "y": {"targets": [], "mask": None}})
        self.assertEqual(r["masks_identical"], 1)
        self.assertEqual(r["mask_pixel_diffs"], [3])

    def test_a_missing_prompt_is_an_error(self):
        with self.assertRaisesRegex(ValueError, "'x' is missing"):
            answer_parity.answer_parity({"x": {"targets": [], "mask": None}}, {})


if __name__ == "__main__":
    unittest.main()

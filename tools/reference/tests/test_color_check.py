"""color_check: the Python mirror of the daemon's colour check parses the same phrase
table as engine/post/color_check.cc, names the same pixels and lowers the same targets."""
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
import color_check as C  # noqa: E402
from check_mirror_cases import exact_answers, expect_model_values  # noqa: E402

TABLES = os.path.join(HERE, "..", "..", "..", "tests", "engine")


def table(name):
    with open(os.path.join(TABLES, name)) as f:
        return json.load(f)["cases"]


def target(score, x1, y1, x2, y2):
    return {"box": [x1, y1, x2, y2], "score": score}


def two_blocks():
    """tests/engine/color_check_test.cc's frame: 40 x 20 grey water, a red block at x 0-9
    and a blue one at x 20-29 (rows 5-14)."""
    rgb = np.full((20, 40, 3), (110, 120, 125), np.uint8)
    rgb[5:15, 0:10] = (200, 40, 40)
    rgb[5:15, 20:30] = (30, 85, 170)
    return rgb


def red_hits():
    """The red map of two_blocks(), by hand."""
    hits = np.zeros((20, 40), np.uint8)
    hits[5:15, 0:10] = 1
    return hits


class ParseTest(unittest.TestCase):
    def test_the_phrase_table(self):
        cases = table("color_check_phrases.json")
        self.assertGreaterEqual(len(cases), 20)
        for e in cases:
            with self.subTest(prompt=e["prompt"]):
                self.assertEqual(C.parse(e["prompt"]), e.get("color"))

    def test_any_text_is_safe(self):
        self.assertIsNone(C.parse(""))
        self.assertIsNone(C.parse(" ..//--  \t\n"))
        self.assertIsNone(C.parse("le bateau \xe0 rouge"))
        self.assertEqual(C.parse("9" * 5000 + " red"), "red")


class PixelTest(unittest.TestCase):
    def test_the_pixel_table(self):
        cases = table("color_check_pixels.json")
        self.assertGreaterEqual(len(cases), 9)
        for e in cases:
            with self.subTest(rgb=e["rgb"]):
                named = C.name_pixels(np.array([[e["rgb"]]], np.uint8))
                self.assertEqual(C.NAMES[named[0, 0]], e["name"])

    def test_the_map_of_a_frame_at_the_model_size(self):
        hits, sx, sy = C.color_hits(two_blocks(), (20, 40), "stretch", "red")
        np.testing.assert_array_equal(hits, red_hits())
        self.assertEqual((sx, sy), (1, 1))
        hits, sx, sy = C.color_hits(two_blocks(), (10, 20), "stretch", "blue")
        self.assertEqual((hits.shape, sx, sy), ((10, 20), 0.5, 0.5))
        # Resized as the engine resizes (bilinear): the block, its edge rows blended.
        self.assertTrue(hits[3:7, 10:15].all())
        self.assertEqual(int(hits[:, :10].sum() + hits[:, 15:].sum()), 0)


class ObjectSharesTest(unittest.TestCase):
    def test_the_box_less_its_ring(self):
        # Frame pixels are twice the map's: scale 0.5, as the engine test.
        s = C.object_shares(red_hits(), 0.5, 0.5, [[0, 10, 20, 30],       # the red block
                                                   [40, 10, 60, 30],      # the blue one
                                                   [200, 200, 260, 260]])  # off the map
        # Ring: x -7..17 clamped 0..17, y -2..22 clamped 0..20: no red outside the box.
        self.assertEqual(s, [1.0, 0.0, 0.0])
        # Half the box red; its ring (x 4..16, y -1..15 clamped to 0..15: 12 x 15 - 4 x 6
        # = 156 pixels) with 24 red ones.
        hits = np.zeros((20, 40), np.uint8)
        hits[4:10, 10:12] = hits[2:14, 4:6] = 1
        self.assertAlmostEqual(C.object_shares(hits, 1, 1, [[8, 4, 12, 10]])[0],
                               12 / 24 - 24 / 156)

    def test_a_box_inside_a_region_of_its_colour_gets_nothing(self):
        # Water or sky of the colour: the box holds no more of it than its surroundings.
        self.assertEqual(C.object_shares(np.ones((20, 40), np.uint8), 1, 1, [[15, 5, 25, 15]]),
                         [0.0])

    def test_scale_maps_frame_pixels_to_the_map(self):
        hits = red_hits()
        # The red block in a frame twice the map's size, and the same box at scale 1: half
        # of it is off the block (and, clamped, off the map).
        self.assertEqual(C.object_shares(hits, 0.5, 0.5, [[0, 10, 20, 30]]),
                         C.object_shares(hits, 1, 1, [[0, 5, 10, 15]]))
        self.assertLess(C.object_shares(hits, 1, 1, [[0, 10, 20, 30]])[0], 0.5)


class FactorsTest(unittest.TestCase):
    def test_as_the_engine_test(self):
        p = C.DEFAULTS
        hits = red_hits()
        ts = [target(0.9, 20, 5, 30, 15),   # blue: lowered
              target(0.5, 0, 5, 10, 15),    # red: the best share
              target(0.05, 2, 6, 8, 14),    # red too, no candidate: kept
              target(0.04, 32, 2, 38, 18)]  # water, no candidate: lowered all the same
        shares = C.object_shares(hits, 1, 1, [t["box"] for t in ts])
        self.assertEqual(C.factors(shares, ts, **p), [0.1, 1, 1, 0.1])
        # The only red box is no candidate: the best candidate share (0) is below
        # min_share, nothing is lowered.
        ts = [target(0.9, 20, 5, 30, 15), target(0.01, 0, 5, 10, 15)]
        shares = C.object_shares(hits, 1, 1, [t["box"] for t in ts])
        self.assertEqual(shares, [0.0, 1.0])
        self.assertEqual(C.factors(shares, ts, **p), [1, 1])

    def test_a_frame_with_little_of_the_colour_lowers_nothing(self):
        ts = [target(0.9, 0, 0, 1, 1), target(0.5, 0, 0, 1, 1)]
        self.assertEqual(C.factors([0.19, 0.0], ts, **C.DEFAULTS), [1, 1])
        self.assertEqual(C.factors([0.21, 0.0], ts, **C.DEFAULTS), [1, 0.1])

    def test_a_non_candidate_does_not_set_the_best_share(self):
        # 0.08 < 0.1 x 0.9: its share of 1 is no measure; the best candidate's (0.4) is.
        ts = [target(0.9, 0, 0, 1, 1), target(0.5, 0, 0, 1, 1), target(0.08, 0, 0, 1, 1)]
        self.assertEqual(C.factors([0.4, 0.11, 1.0], ts, **C.DEFAULTS), [1, 1, 1])
        self.assertEqual(C.factors([0.4, 0.09, 1.0], ts, **C.DEFAULTS), [1, 0.1, 1])
        p = dict(C.DEFAULTS, share_ratio=0.5, mismatch_factor=0.3)
        self.assertEqual(C.factors([0.4, 0.19, 0.0], ts, **p), [1, 0.3, 0.3])

    def test_every_candidate_ratio_has_a_candidate(self):
        # The engine holds scores as floats: at candidate_ratio 1 the best (0.1, a float
        # above the double 0.1) is still its own candidate.
        ts = [target(0.1, 0, 0, 1, 1), target(0.05, 0, 0, 1, 1)]
        self.assertEqual(C.factors([0.5, 0.0], ts, **dict(C.DEFAULTS, candidate_ratio=1)),
                         [1, 0.1])

    def test_rescore_sorts_cuts_and_leaves_colourless_prompts(self):
        hits = red_hits()
        rec = {"id": "x", "targets": [target(0.9, 20, 5, 30, 15), target(0.5, 0, 5, 10, 15),
                                      target(0.009, 32, 2, 38, 18)]}
        out = C.rescore(rec, lambda: (hits, 1, 1), C.DEFAULTS)
        self.assertEqual([t["box"] for t in out["targets"]], [[0, 5, 10, 15], [20, 5, 30, 15]])
        self.assertEqual([round(t["score"], 6) for t in out["targets"]], [0.5, 0.09])
        self.assertIs(C.rescore(rec, lambda: None, C.DEFAULTS), rec)
        empty = {"id": "y", "targets": []}
        self.assertIs(C.rescore(empty, lambda: (hits, 1, 1), C.DEFAULTS), empty)


class MainTest(unittest.TestCase):
    def test_scores_a_predictions_file_and_writes_the_rescored_one(self):
        with tempfile.TemporaryDirectory() as tmp:
            path, records = exact_answers(tmp)
            # Half the tiny set's prompts name a colour ("the red boat on the left"), each
            # answered with its one box, the red one, on a frame of the image folder.
            anns = [D.read_annotation(tmp, r["id"]) for r in records]
            red = [a for a in anns if C.parse(a["prompt"]) == "red"]
            self.assertEqual(len(red), len(records) // 2)
            for a in red:
                self.assertTrue(os.path.exists(os.path.join(tmp, "image", a["frame"] + ".jpg")))
            out, js = os.path.join(tmp, "o.jsonl"), os.path.join(tmp, "r.json")
            self.assertEqual(C.main(["--data", tmp, "--split", "train", "--predictions", path,
                                     "--out", out, "--json", js, "--sweep"]), 0)
            with open(js) as f:
                rows = json.load(f)
            self.assertEqual([r["name"] for r in rows[:2]], ["off", "engine"])
            self.assertEqual(len(rows), 2 + 2 * 3 * 3 * 2)
            self.assertAlmostEqual(rows[0]["all"]["ap50"], 100.0)
            self.assertAlmostEqual(rows[0]["colour"]["ap50"], 100.0)
            self.assertAlmostEqual(rows[1]["colour"]["ap50"], 100.0)  # the red box kept
            checked = M.read_predictions(out)
            self.assertEqual(len(checked), len(records))
            self.assertEqual(checked, M.read_predictions(path))
            self.assertEqual(C.main(["--data", tmp, "--split", "train", "--predictions",
                                     os.path.join(tmp, "missing.jsonl")]), 1)
            expect_model_values(self, C.main, tmp, path, "color_share_ratio", "share_ratio",
                                0.5, 0.1)

    def test_lowers_a_box_of_another_colour(self):
        with tempfile.TemporaryDirectory() as tmp:
            path, records = exact_answers(tmp)
            # Each red prompt also answered with the white boat: lowered to 0.05.
            white = [70, 30, 110, 70]
            for r in records:
                if len(r["targets"]) == 1:
                    r["targets"].append({"box": white, "score": 0.5})
            M.write_predictions(path, records)
            out = os.path.join(tmp, "o.jsonl")
            self.assertEqual(C.main(["--data", tmp, "--split", "train", "--predictions", path,
                                     "--out", out]), 0)
            red = [r for r in M.read_predictions(out).values() if r["id"].endswith("_0")]
            self.assertEqual(len(red), len(records) // 2)
            for r in red:
                self.assertEqual([round(t["score"], 6) for t in r["targets"]], [0.5, 0.05])
                self.assertEqual(r["targets"][1]["box"], white)


if __name__ == "__main__":
    unittest.main()

"""position_check: the Python mirror of the daemon's position check parses the same
phrase table as engine/post/position_check.cc and lowers the same targets."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from potamoi_ref import metrics as M  # noqa: E402
import position_check as P  # noqa: E402
from check_mirror_cases import exact_answers, expect_model_values  # noqa: E402

PHRASES = os.path.join(HERE, "..", "..", "..", "tests", "engine", "position_check_phrases.json")


def target(score, x1, x2):
    return {"box": [x1, 0, x2, 10], "score": score}


class ParseTest(unittest.TestCase):
    def test_the_phrase_table(self):
        with open(PHRASES) as f:
            cases = json.load(f)["cases"]
        self.assertGreaterEqual(len(cases), 20)
        for e in cases:
            c = P.parse(e["prompt"])
            with self.subTest(prompt=e["prompt"]):
                self.assertEqual(c["side"], e.get("side"))
                self.assertEqual(c["order"], e.get("order"))
                self.assertEqual(c["order_count"], e.get("order_count", 1))

    def test_thirds(self):
        self.assertEqual([P.side_of(x, 640) for x in (0, 213.3, 213.4, 426.6, 426.7, 640)],
                         ["left", "left", "center", "center", "right", "right"])


class SoupTest(unittest.TestCase):
    def test_the_committed_soup_is_the_generators_output(self):
        import make_prompt_check_soups as S
        self.assertEqual(*S.committed_and_generated("position_check_soup.json"),
                         "position_check_soup.json is stale: run make_prompt_check_soups.py")


class FactorsTest(unittest.TestCase):
    def test_as_the_engine_test(self):
        # The cases of tests/engine/position_check_test.cc, frame 600 px wide.
        p = P.DEFAULTS
        ts = [target(0.9, 10, 60), target(0.8, 150, 270), target(0.7, 450, 560),
              target(0.6, 180, 210)]
        self.assertEqual(P.factors(P.parse("the boats on the left"), ts, 600, **p), [1, 0.1, 0.1, 1])
        self.assertEqual(P.factors(P.parse("the boat in the middle"), ts, 600, **p),
                         [0.1, 1, 0.1, 0.1])
        ts = [target(0.9, 300, 340), target(0.8, 100, 120), target(0.4, 200, 220),
              target(0.05, 0, 10)]
        self.assertEqual(P.factors(P.parse("the two leftmost boats"), ts, 600, **p), [0.3, 1, 1, 1])
        self.assertEqual(P.factors(P.parse("the rightmost boat"), ts, 600, **p), [1, 0.3, 0.3, 1])
        ts = [target(0.9, 500, 520), target(0.8, 100, 140), target(0.5, 420, 440)]
        self.assertEqual(P.factors(P.parse("the leftmost boat on the right"), ts, 600, **p),
                         [0.3, 0.1, 1])

    def test_rescore_sorts_cuts_and_leaves_plain_prompts(self):
        rec = {"id": "x", "targets": [target(0.9, 500, 600), target(0.5, 0, 10),
                                      target(0.009, 600, 620)]}
        out = P.rescore(rec, "the boat on the left", 640, P.DEFAULTS)
        self.assertEqual([round(t["score"], 6) for t in out["targets"]], [0.5, 0.09])
        self.assertIs(P.rescore(rec, "the red boat", 640, P.DEFAULTS), rec)


class MainTest(unittest.TestCase):
    def test_scores_a_predictions_file_and_writes_the_rescored_one(self):
        with tempfile.TemporaryDirectory() as tmp:
            path, records = exact_answers(tmp)
            out, js = os.path.join(tmp, "o.jsonl"), os.path.join(tmp, "r.json")
            self.assertEqual(P.main(["--data", tmp, "--split", "train", "--predictions", path,
                                     "--out", out, "--json", js, "--sweep"]), 0)
            with open(js) as f:
                rows = json.load(f)
            self.assertEqual([r["name"] for r in rows[:2]], ["off", "engine"])
            self.assertEqual(len(rows), 2 + 4 * 5 * 3)
            self.assertAlmostEqual(rows[0]["all"]["ap50"], 100.0)
            self.assertEqual(len(M.read_predictions(out)), len(records))
            self.assertEqual(P.main(["--data", tmp, "--split", "train", "--predictions",
                                     os.path.join(tmp, "missing.jsonl")]), 1)
            expect_model_values(self, P.main, tmp, path, "position_order_factor", "order_factor",
                                0.5, 0.1)


if __name__ == "__main__":
    unittest.main()

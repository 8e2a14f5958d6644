"""radar_check: the Python mirror of the daemon's radar check parses the same phrase table
as engine/post/radar_check.cc and lowers the same targets."""
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from potamoi_ref import metrics as M  # noqa: E402
import radar_check as R  # noqa: E402
from check_mirror_cases import exact_answers, expect_model_values  # noqa: E402

PHRASES = os.path.join(HERE, "..", "..", "..", "tests", "engine", "radar_check_phrases.json")


def target(score, count, rng=0.0, vel=0.0):
    t = {"box": [0, 0, 1, 1], "score": score, "radar_point_count": count}
    if count:
        t.update(range_m=rng, radial_velocity_mps=vel)
    return t


class ParseTest(unittest.TestCase):
    def test_the_phrase_table(self):
        with open(PHRASES) as f:
            cases = json.load(f)["cases"]
        self.assertGreaterEqual(len(cases), 31)
        for e in cases:
            c = R.parse(e["prompt"])
            with self.subTest(prompt=e["prompt"]):
                self.assertEqual(c.get("max_range_m"), e.get("max_range_m"))
                self.assertEqual(c.get("min_range_m"), e.get("min_range_m"))
                self.assertAlmostEqual(c.get("min_speed_mps", -1), e.get("min_speed_mps", -1),
                                       places=5)
                self.assertEqual(c["motion"], e.get("motion"))
                self.assertEqual(c["order"], e.get("order"))
                self.assertEqual(c["order_count"], e.get("order_count", 1))


class SoupTest(unittest.TestCase):
    def test_the_committed_soup_is_the_generators_output(self):
        import make_prompt_check_soups as S
        self.assertEqual(*S.committed_and_generated("radar_check_soup.json"),
                         "radar_check_soup.json is stale: run make_prompt_check_soups.py")


class FactorsTest(unittest.TestCase):
    def test_contradictions_and_order(self):
        p = R.DEFAULTS
        c = R.parse("the boats within 30 meters approaching us")
        ts = [target(0.9, 3, 20, -1), target(0.8, 3, 45, -1), target(0.7, 2, 25, 0.1),
              target(0.6, 0), target(0.5, 1, 30, -0.3)]
        self.assertEqual(R.factors(c, ts, **p), [1, 0.1, 0.1, 1, 1])
        ts = [target(0.9, 3, 40), target(0.8, 3, 12), target(0.5, 0), target(0.4, 3, 20),
              target(0.05, 3, 2)]
        self.assertEqual(R.factors(R.parse("the two nearest boats"), ts, **p), [0.3, 1, 1, 1, 1])
        self.assertEqual(R.factors(R.parse("the farthest boat"), ts, **p), [1, 0.3, 1, 0.3, 1])
        self.assertEqual(R.factors(R.parse("the nearest boat farther than 15 m"), ts, **p),
                         [0.3, 0.1, 1, 1, 0.1])
        # Speeds, crossing and the fastest, as radar_check_test.cc's SpeedCrossingAndFastest.
        ts = [target(0.9, 3, 40, 0.1), target(0.8, 3, 30, -2.5), target(0.7, 3, 20, 0.6),
              target(0.6, 0)]
        self.assertEqual(R.factors(R.parse("the boat faster than 2 m/s"), ts, **p), [0.3, 1, 1, 1])
        self.assertEqual(R.factors(R.parse("the boat crossing our path"), ts, **p), [1, 0.1, 1, 1])
        self.assertEqual(R.factors(R.parse("the fastest boat"), ts, **p), [0.3, 1, 0.3, 1])
        self.assertEqual(R.factors(R.parse("the two fastest boats"), ts, **p), [0.3, 1, 1, 1])

    def test_rescore_sorts_cuts_and_leaves_plain_prompts(self):
        rec = {"id": "x", "targets": [target(0.9, 3, 50), target(0.005, 0), target(0.008, 3, 5)]}
        out = R.rescore(rec, "the boat within 10 m", R.DEFAULTS)
        # 0.9 -> 0.09 (too far); 0.008 stays; 0.005 has no radar answer; 0.0008 would be cut,
        # but nothing falls under 0.001 here.
        self.assertEqual([round(t["score"], 6) for t in out["targets"]], [0.09, 0.008, 0.005])
        cut = R.rescore({"id": "x", "targets": [target(0.009, 3, 50)]}, "within 10 m", R.DEFAULTS)
        self.assertEqual(cut["targets"], [])
        self.assertIs(R.rescore(rec, "the red boat", R.DEFAULTS), rec)


class MainTest(unittest.TestCase):
    def test_scores_a_predictions_file_and_writes_the_rescored_one(self):
        with tempfile.TemporaryDirectory() as tmp:
            path, records = exact_answers(tmp, radar_point_count=2, range_m=10.0,
                                          radial_velocity_mps=0.0)
            out, js = os.path.join(tmp, "o.jsonl"), os.path.join(tmp, "r.json")
            self.assertEqual(R.main(["--data", tmp, "--split", "train", "--predictions", path,
                                     "--out", out, "--json", js]), 0)
            with open(js) as f:
                rows = json.load(f)
            self.assertEqual([r["name"] for r in rows], ["off", "engine"])
            self.assertAlmostEqual(rows[0]["all"]["ap50"], 100.0)
            self.assertEqual(len(M.read_predictions(out)), len(records))
            self.assertEqual(R.main(["--data", tmp, "--split", "train", "--predictions",
                                     os.path.join(tmp, "missing.jsonl")]), 1)
            expect_model_values(self, R.main, tmp, path, "radar_order_factor", "order_factor",
                                0.5, 0.1)


if __name__ == "__main__":
    unittest.main()

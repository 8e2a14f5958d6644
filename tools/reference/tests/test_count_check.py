"""count_check: the Python mirror of the daemon's count check parses the same phrase
table as engine/post/count_check.cc and lowers the same targets."""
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
from potamoi_ref.safetensors_io import save_safetensors  # noqa: E402
import count_check as N  # noqa: E402
from check_mirror_cases import exact_answers  # noqa: E402

PHRASES = os.path.join(HERE, "..", "..", "..", "tests", "engine", "count_check_phrases.json")


def target(score):
    return {"box": [0, 0, 10, 10], "score": score}


class ParseTest(unittest.TestCase):
    def test_the_phrase_table(self):
        with open(PHRASES) as f:
            cases = json.load(f)["cases"]
        self.assertGreaterEqual(len(cases), 20)
        for e in cases:
            with self.subTest(prompt=e["prompt"]):
                self.assertEqual(N.parse(e["prompt"]), e["count"])

    def test_numbers_beyond_a_hundred_are_no_count(self):
        self.assertEqual(N.parse("1000 boats"), 0)
        self.assertEqual(N.parse("boat"), 1)


class FactorsTest(unittest.TestCase):
    def test_as_the_engine_test(self):
        # tests/engine/count_check_test.cc: the best, then the first of two equals, keep.
        ts = [target(s) for s in (0.3, 0.9, 0.5, 0.5, 0.1)]
        self.assertEqual(N.factors(2, ts, 0.5), [0.5, 1, 1, 0.5, 0.5])
        for count in (0, 5, 6):
            self.assertEqual(N.factors(count, ts, 0.5), [1.0] * 5)

    def test_rescore_sorts_cuts_and_leaves_uncounted_prompts(self):
        rec = {"id": "x", "targets": [target(0.9), target(0.5), target(0.0015)]}
        out = N.rescore(rec, "the boat", N.DEFAULTS)
        self.assertEqual([round(t["score"], 6) for t in out["targets"]], [0.9, 0.25])
        self.assertIs(N.rescore(rec, "the boats", N.DEFAULTS), rec)
        self.assertIs(N.rescore(rec, "the three boats", N.DEFAULTS), rec)


class MainTest(unittest.TestCase):
    def test_scores_a_predictions_file_and_writes_the_rescored_one(self):
        with tempfile.TemporaryDirectory() as tmp:
            path, records = exact_answers(tmp)
            # Each prompt answered with its box at 0.5 and a wrong one at 0.4: the count
            # check halves the wrong one where the prompt names one target.
            for r in records:
                r["targets"].append({"box": [0, 0, 3, 3], "score": 0.4})
            M.write_predictions(path, records)
            anns = {r["id"]: D.read_annotation(tmp, r["id"]) for r in records}
            counted = [i for i, a in anns.items() if N.parse(a["prompt"]) == 1]
            self.assertTrue(counted)
            out, js = os.path.join(tmp, "o.jsonl"), os.path.join(tmp, "r.json")
            self.assertEqual(N.main(["--data", tmp, "--split", "train", "--predictions", path,
                                     "--out", out, "--json", js, "--sweep"]), 0)
            with open(js) as f:
                rows = json.load(f)
            self.assertEqual([r["name"] for r in rows[:2]], ["off", "engine"])
            self.assertEqual(len(rows), 2 + 9)
            checked = M.read_predictions(out)
            for i in counted:
                self.assertEqual([round(t["score"], 6) for t in checked[i]["targets"]], [0.5, 0.2])
            self.assertEqual(N.main(["--data", tmp, "--split", "train", "--predictions",
                                     os.path.join(tmp, "missing.jsonl")]), 1)
            # --model: the file's own value; a file that is no model fails.
            model = os.path.join(tmp, "m.safetensors")
            save_safetensors(model, {"w": np.zeros(2, np.float32)},
                             {"config": json.dumps({"rec_head": {"count_beyond_factor": 0.25}})})
            args = ["--data", tmp, "--split", "train", "--predictions", path]
            self.assertEqual(N.main(args + ["--model", model, "--json", js]), 0)
            with open(js) as f:
                row = json.load(f)[1]
            self.assertEqual((row["name"], row["params"]["beyond_factor"]), ("model", 0.25))
            self.assertEqual(N.main(args + ["--model", path]), 1)


if __name__ == "__main__":
    unittest.main()

"""The generator's labels against its prompts' text (label_audit.py), on a set potamoi-synth
generates here with a seed of its own."""

import copy
import json
import os
import subprocess
import tempfile
import unittest

from synth import label_audit as L


def synth_binary():
    return os.path.join(os.environ.get("POTAMOI_BINARY_DIR", "build"), "tools", "synth",
                        "potamoi-synth")


class LabelAuditTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.root = os.path.join(cls.tmp.name, "set")
        subprocess.run([synth_binary(), "generate", "--out", cls.root, "--num", "600", "--seed",
                        "11", "--width", "320", "--height", "180", "--threads", "2"],
                       check=True, stdout=subprocess.DEVNULL, timeout=300)
        names = sorted(os.listdir(os.path.join(cls.root, "annotations")))
        cls.samples = []
        for n in names:
            with open(os.path.join(cls.root, "annotations", n), encoding="utf-8") as f:
                cls.samples.append(json.load(f))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_every_target_is_what_the_prompt_says(self):
        self.assertEqual(len(self.samples), 600)
        self.assertEqual(L.audit_dataset(self.root), [])

    def test_the_set_exercises_every_kind_of_condition(self):
        # Else a clean audit would say little: each condition appears in some prompts.
        parsed = [L.parse_prompt(a["prompt"]) for a in self.samples]
        for field in ("color", "size", "region", "motion", "max_distance_m", "min_distance_m",
                      "min_speed_mps", "superlative"):
            self.assertGreater(sum(getattr(c, field) is not None for c in parsed), 5, field)
        self.assertGreater(sum(c.count > 0 for c in parsed), 5)

    def test_a_wrong_label_is_found(self):
        # Planted errors: the audit must see each of them.
        with_two = next(a for a in self.samples if len(a["targets"]) >= 2
                        and not L.parse_prompt(a["prompt"]).count)
        dropped = copy.deepcopy(with_two)
        dropped["targets"] = dropped["targets"][:1]
        self.assertTrue(L.audit_sample(dropped))
        limited = next(a for a in self.samples
                       if L.parse_prompt(a["prompt"]).max_distance_m is not None)
        moved = copy.deepcopy(limited)
        target = moved["targets"][0]["instance"]
        for o in moved["objects"]:
            if o["instance"] == target:
                o["distance_m"] = L.parse_prompt(moved["prompt"]).max_distance_m + 0.01
        self.assertTrue(L.audit_sample(moved))
        recoloured = copy.deepcopy(next(a for a in self.samples if a["query"].get("color")))
        recoloured["query"]["color"] = "green" if recoloured["query"]["color"] != "green" else "red"
        self.assertTrue(L.audit_sample(recoloured))


if __name__ == "__main__":
    unittest.main()

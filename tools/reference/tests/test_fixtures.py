import json
import os
import tempfile
import unittest

import torch

import fixtures
from potamoi_ref.checkpoint import load_inference
from potamoi_ref.safetensors_io import load_safetensors


class FixturesTest(unittest.TestCase):
    def test_write_and_recompute(self):
        with tempfile.TemporaryDirectory() as d:
            fixtures.main(["--out", d])
            total = sum(os.path.getsize(os.path.join(d, n)) for n in os.listdir(d))
            self.assertLess(total, 5_000_000)
            with open(os.path.join(d, "index.json")) as f:
                index = json.load(f)
            inputs, _ = load_safetensors(os.path.join(d, "inputs.safetensors"))
            outputs, _ = load_safetensors(os.path.join(d, "outputs.safetensors"))
            self.assertEqual(set(index["outputs"]), set(outputs))
            model, meta, _ = load_inference(os.path.join(d, "model.safetensors"))
            self.assertEqual(meta["name"], "tiny")
            mask = inputs["input.mask"]
            self.assertNotEqual(int(mask[0].sum()), int(mask[1].sum()))  # padding is exercised
            with torch.no_grad():
                dbg, _ = model.forward_debug(inputs["input.image"], inputs["input.rvp"], inputs["input.ids"], mask)
            for k, v in dbg.items():
                self.assertTrue(torch.equal(v, outputs[k]), k)
            for b in range(2):
                self.assertGreater(len(outputs[f"decode{b}.boxes"]), 0)
                self.assertEqual(list(outputs[f"decode{b}.mask"].shape), index["decode"][b]["orig_hw"])
            for name in ("img.stage0", "rad.arw1", "mhsca1.k", "pan.p5", "rec0", "res.seg8", "seg"):
                self.assertIn(name, outputs)


if __name__ == "__main__":
    unittest.main()

import copy
import os
import tempfile
import unittest

import torch

import average_checkpoints as soup_cli
from potamoi_ref.checkpoint import export_inference, load_checkpoint, load_inference, save_checkpoint
from potamoi_ref.config import load_config
from potamoi_ref.reparam import reparameterize
from potamoi_ref.tokenizer import default_tokenizer_bytes
from tests.util import cfg_with, inputs_for, max_rel_err, random_model


class AverageCheckpointsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cfg = load_config("tiny")
        cls.tok = default_tokenizer_bytes(200)
        cls.a = random_model(cls.cfg, seed=1).eval()
        cls.b = random_model(cls.cfg, seed=2).eval()
        cls.ia, cls.ib = reparameterize(cls.a), reparameterize(cls.b)

    def test_weighted_mean_over_mixed_inputs(self):
        # A training-form .pt and an exported .safetensors: both are averaged in the
        # inference form, with the weights normalised.
        with tempfile.TemporaryDirectory() as d:
            ck = os.path.join(d, "a.pt")
            save_checkpoint(self.a, ck, tokenizer=self.tok, version="a")
            st = os.path.join(d, "b.safetensors")
            export_inference(self.b, st, self.tok, "b")
            out = os.path.join(d, "soup.pt")
            soup_cli.main([ck, st, "--weights", "3", "1", "--out", out])
            soup, info = load_checkpoint(out)
            self.assertEqual(info["form"], "inference")
            self.assertEqual(info["version"], "soup-a+b")
            self.assertEqual(info["tokenizer"], self.tok)
            sa, sb = self.ia.state_dict(), self.ib.state_dict()
            for k, v in soup.state_dict().items():
                if v.is_floating_point():
                    torch.testing.assert_close(v, 0.75 * sa[k] + 0.25 * sb[k], rtol=1e-5, atol=1e-6)

    def test_soup_of_one_model_is_that_model(self):
        x = inputs_for(self.cfg)
        with tempfile.TemporaryDirectory() as d:
            st = os.path.join(d, "a.safetensors")
            export_inference(self.a, st, self.tok, "a")
            out = os.path.join(d, "soup.safetensors")
            soup_cli.main([st, st, "--out", out, "--version", "same"])
            soup, meta, tok = load_inference(out)
            self.assertEqual((meta["version"], tok), ("same", self.tok))
            with torch.no_grad():
                want, _ = self.ia.forward_debug(*x)
                got, _ = soup.forward_debug(*x)
            for k in want:
                self.assertLess(max_rel_err(got[k], want[k]), 1e-5, k)

    def test_thresholds_may_differ_and_come_from_the_last_model(self):
        other = copy.deepcopy(self.ib)
        other.cfg["rec_head"]["score_threshold"] = 0.3
        soup = soup_cli.average_models([self.ia, other])
        self.assertEqual(soup.cfg["rec_head"]["score_threshold"], 0.3)

    def test_refuses_what_cannot_be_averaged(self):
        vision_only = reparameterize(random_model(cfg_with("tiny", vision_only=True)).eval())
        with self.assertRaisesRegex(ValueError, "different configuration"):
            soup_cli.average_models([vision_only, self.ia])
        with self.assertRaisesRegex(ValueError, "at least two"):
            soup_cli.average_models([self.ia])
        with self.assertRaisesRegex(ValueError, "weight"):
            soup_cli.average_models([self.ia, self.ib], [1.0])
        with self.assertRaisesRegex(ValueError, "weight"):
            soup_cli.average_models([self.ia, self.ib], [0.0, 0.0])
        with tempfile.TemporaryDirectory() as d:
            ck = os.path.join(d, "no-tokenizer.pt")
            save_checkpoint(self.a, ck)
            with self.assertRaises(SystemExit):  # a usage error, no file written
                soup_cli.main([ck, ck, "--out", os.path.join(d, "soup.pt")])
            self.assertFalse(os.path.exists(os.path.join(d, "soup.pt")))
            other_tok = os.path.join(d, "other-tokenizer.pt")
            save_checkpoint(self.a, other_tok, tokenizer=default_tokenizer_bytes(100))
            with_tok = os.path.join(d, "tokenizer.pt")
            save_checkpoint(self.b, with_tok, tokenizer=self.tok)
            with self.assertRaises(SystemExit):
                soup_cli.main([other_tok, with_tok, "--out", os.path.join(d, "soup.pt")])
            self.assertFalse(os.path.exists(os.path.join(d, "soup.pt")))


if __name__ == "__main__":
    unittest.main()

import unittest

import torch

from potamoi_ref.config import load_config
from potamoi_ref.model import Potamoi
from tests.util import cfg_with, inputs_for, random_model


def expected_rec_shapes(cfg, batch, hw):
    rh = cfg["rec_head"]
    return [(batch, 4 * rh["reg_max"] + rh["nc"], hw[0] // s, hw[1] // s) for s in (8, 16, 32, 64)]


class ShapeTest(unittest.TestCase):
    def check_forward(self, cfg, hw=None, batch=2):
        hw = hw or cfg["input_size"]
        m = random_model(cfg)
        x = inputs_for(cfg, batch, hw)
        with torch.no_grad():
            out = m(*x)
            self.assertEqual([tuple(r.shape) for r in out["rec"]], expected_rec_shapes(cfg, batch, hw))
            self.assertEqual(tuple(out["seg"].shape), (batch, 2, *hw))
            self.assertNotIn("seg_aux", out)
            m.train()
            out = m(*x)
        self.assertEqual([tuple(s.shape) for s in out["seg_aux"]], [(batch, 2, *hw)] * 2)
        return m

    def test_tiny(self):
        self.check_forward(load_config("tiny"))

    def test_nano(self):
        cfg = load_config("nano")
        m = self.check_forward(cfg, batch=2)  # training needs batch >= 2 (BN after the 1x1 SPPM bin)
        dbg, _ = m.eval().forward_debug(*inputs_for(cfg, 1))
        for s, c in enumerate(cfg["image_encoder"]["dims"]):
            self.assertEqual(tuple(dbg[f"img.stage{s}"].shape), (1, c, 256 // (4 * 2 ** s), 256 // (4 * 2 ** s)))
            self.assertEqual(dbg[f"rad.stage{s}"].shape, dbg[f"img.stage{s}"].shape)

    def test_other_input_size_resizes_pos(self):
        self.check_forward(load_config("tiny"), hw=(192, 128))

    def test_vision_only_has_no_radar(self):
        cfg = cfg_with("tiny", vision_only=True)
        m = self.check_forward(cfg)
        self.assertFalse(any(k.startswith(("rad.", "arw.")) for k in m.state_dict()))
        img, _, ids, mask = inputs_for(cfg)
        with torch.no_grad():
            self.assertEqual(m.eval()(img, None, ids, mask)["seg"].shape[1], 2)

    def test_mhca_mode(self):
        self.check_forward(cfg_with("tiny", **{"mhsca.mode": "mhca"}))

    def test_sa24_constructs(self):
        m = Potamoi(load_config("sa24"))
        n = sum(p.numel() for p in m.parameters())
        self.assertGreater(n, 40_000_000)
        self.assertEqual(tuple(m.mhsca["1"].pos_s.shape), (1, 128, 80, 80))


if __name__ == "__main__":
    unittest.main()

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


class ArwScaleTest(unittest.TestCase):
    """The paper's ARW shrinks the radar features ~C-fold twice over; the scaled softmax
    keeps them at the input's scale (why: docs/model-card.md, "The radar is not used")."""

    def test_scaled_softmax_keeps_the_feature_scale(self):
        from potamoi_ref.infer import ARW
        torch.manual_seed(0)
        c = 64
        r = torch.randn(2, c, 10, 12)
        paper, scaled = ARW(c), ARW(c, scaled_softmax=True)
        scaled.load_state_dict(paper.state_dict())
        with torch.no_grad():
            h = paper.proj(r)
            w_paper = torch.softmax(h.mean((2, 3), keepdim=True), dim=1)
            cw = h * w_paper * c
            expected = cw * scaled.spatial(cw)  # eq. 1-2 with W_CA = C x softmax
            torch.testing.assert_close(scaled(r), expected)
            rms = lambda x: float(x.pow(2).mean().sqrt())  # noqa: E731
            # At PyTorch's default init: paper ~3e-4 of the input, scaled ~5e-2 (the GELU
            # spatial gate of small values still halves and shrinks it).
            self.assertLess(rms(paper(r)), 1e-3 * rms(r))
            self.assertGreater(rms(scaled(r)), 1e-2 * rms(r))

    def test_config_switches_every_fused_stage(self):
        cfg = load_config("tiny")
        cfg["radar_encoder"]["arw_channel_weights"] = "scaled_softmax"
        m = Potamoi(cfg)
        gains = [a.channel_gain for a in m.arw.values()]
        self.assertEqual(gains, [float(cfg["image_encoder"]["dims"][i]) for i in (1, 2, 3)])
        self.assertEqual([a.channel_gain for a in Potamoi(load_config("tiny")).arw.values()], [1.0] * 3)
        # The inference form follows (reparameterize keeps the config).
        from potamoi_ref.reparam import reparameterize
        self.assertEqual([a.channel_gain for a in reparameterize(m).arw.values()], gains)

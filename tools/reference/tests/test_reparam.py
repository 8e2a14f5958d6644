import unittest

import torch
import torch.nn as nn

from potamoi_ref.config import load_config
from potamoi_ref.layers import MobileOneBlock, RepVGGBlock, randomize_bn_
from potamoi_ref.reparam import reparameterize
from tests.util import cfg_with, inputs_for, max_rel_err, random_model

TOL = 1e-4


class BlockFoldTest(unittest.TestCase):
    def fold_check(self, block, cin, hw=9):
        randomize_bn_(block, torch.Generator().manual_seed(3))
        block.eval()
        x = torch.randn(2, cin, hw, hw)
        w, b = block.fold()
        ref = block(x)
        conv = nn.functional.conv2d(x, w, b, stride=getattr(block, "stride", 1), padding=w.shape[-1] // 2,
                                    groups=getattr(block, "groups", 1))
        if getattr(block, "act", "none") == "gelu":
            conv = nn.functional.gelu(conv)
        else:
            conv = torch.relu(conv) if isinstance(block, RepVGGBlock) else conv
        self.assertLess(max_rel_err(conv, ref), 1e-5)

    def test_mobileone_variants(self):
        self.fold_check(MobileOneBlock(4, 6, 3, 2), 4)                   # stem 1: conv + scale
        self.fold_check(MobileOneBlock(6, 6, 3, 2, groups=6), 6)         # stem 2: dw + scale, no skip
        self.fold_check(MobileOneBlock(6, 6, 1), 6)                      # stem 3: conv + skip
        self.fold_check(MobileOneBlock(6, 6, 3, groups=6, act=False), 6)  # RepMixer mixer: all branches

    def test_repvgg(self):
        self.fold_check(RepVGGBlock(5, 5), 5)
        self.fold_check(RepVGGBlock(5, 7), 5)


class ModelReparamTest(unittest.TestCase):
    def check(self, cfg):
        m = random_model(cfg).eval()
        x = inputs_for(cfg)
        im = reparameterize(m)
        with torch.no_grad():
            d1, _ = m.forward_debug(*x)
            d2, _ = im.forward_debug(*x)
        self.assertEqual(set(d1), set(d2))
        for k in d1:
            self.assertLess(max_rel_err(d2[k], d1[k]), TOL, k)
        # No BatchNorm and no layer scale left in the inference form.
        self.assertFalse(any(isinstance(mod, nn.modules.batchnorm._BatchNorm) for mod in im.modules()))
        self.assertFalse(any("layer_scale" in k for k in im.state_dict()))
        return d1

    def test_tiny(self):
        d = self.check(load_config("tiny"))
        for k in ("img.stage3", "mhsca1", "pan.p5", "rec0", "seg"):
            self.assertGreater(float(d[k].std()), 1e-2, k)  # the random model is not degenerate

    def test_tiny_mhca(self):
        self.check(cfg_with("tiny", **{"mhsca.mode": "mhca"}))

    def test_tiny_vision_only(self):
        self.check(cfg_with("tiny", vision_only=True))

    def test_nano(self):
        self.check(load_config("nano"))

    def test_padding_length_does_not_matter(self):
        cfg = load_config("tiny")
        im = reparameterize(random_model(cfg))
        img, rvp, ids, mask = inputs_for(cfg)
        n = int(mask.sum(1).max())
        with torch.no_grad():
            a = im(img, rvp, ids, mask)
            b = im(img, rvp, ids[:, :n], mask[:, :n])
        for x, y in zip(a["rec"] + [a["seg"]], b["rec"] + [b["seg"]]):
            self.assertLess(max_rel_err(y, x), 1e-5)


if __name__ == "__main__":
    unittest.main()

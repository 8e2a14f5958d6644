"""Parameter and MAC counts against the papers (spec §1.1, §2.3, §6.5)."""

import unittest

import torch

from potamoi_ref.config import load_config
from potamoi_ref.fastvit import FastViT
from potamoi_ref.flops import count_macs, example_inputs, group_by_prefix, param_counts
from potamoi_ref.fusion import MHCA, MHSCA
from potamoi_ref.model import Potamoi


def fastvit_with_classifier(name):
    return FastViT(load_config(name)["image_encoder"], classifier=True).eval()


def n_params(m):
    return sum(p.numel() for p in m.parameters())


def classifier_macs(m, hw=256):
    return sum(count_macs(m, (torch.zeros(1, 3, hw, hw),), fn=lambda mm, x: mm.classify(x)).values())


class FusionParamsTest(unittest.TestCase):
    def test_mhsca_qkv_is_6d(self):
        for d, expected in ((128, 768), (256, 1536), (512, 3072)):
            m = MHSCA(d, 4, 7, (4, 4), 50)
            self.assertEqual(m.qkv_params(), expected)
            self.assertEqual(m.qkv_params() + sum(p.numel() for p in m.out.parameters()), 8 * d)

    def test_mhca_is_4d2_plus_4d(self):
        for d, expected in ((128, 66_048), (256, 263_168), (512, 1_050_624)):
            self.assertEqual(n_params(MHCA(d, 8)), expected)

    def test_mhca_macs_match_paper(self):
        # Paper Table (MHCA FLOPs) = 2ND^2 + 2LD^2 + 2NLD at N = 80^2/40^2/20^2, L = 50.
        for d, hw, gmacs in ((128, 80, 293.27e6), (256, 40, 257.23e6), (512, 20, 256.41e6)):
            m = MHCA(d, 8)
            fs, ft, mask = torch.zeros(1, d, hw, hw), torch.zeros(1, 50, d), torch.ones(1, 50)
            macs = sum(count_macs(m, (fs, ft, mask)).values())
            self.assertAlmostEqual(macs / gmacs, 1.0, delta=1e-3)


class FastViTParamsTest(unittest.TestCase):
    def test_sa24_params_and_macs(self):
        m = fastvit_with_classifier("sa24")
        self.assertAlmostEqual(n_params(m) / 21.5e6, 1.0, delta=0.01)
        self.assertAlmostEqual(classifier_macs(m) / 3.8e9, 1.0, delta=0.01)

    def test_t8_and_sa12_against_cards_and_paper(self):
        # Train-time graph with classifier matches the timm cards (4.0M, 11.6M) within 1%.
        # The FastViT paper lists 3.6M / 10.9M; no counting convention reproduces those within a
        # few % (backbone only: 3.17M / 10.41M), so only a loose bound is asserted.
        for name, card, paper, gmacs in (("t8", 4.0e6, 3.6e6, 0.7e9), ("sa12", 11.6e6, 10.9e6, 1.9e9)):
            m = fastvit_with_classifier(name)
            p = n_params(m)
            self.assertAlmostEqual(p / card, 1.0, delta=0.01, msg=name)
            self.assertAlmostEqual(p / paper, 1.0, delta=0.15, msg=f"{name}: {p} vs paper {paper}")
            self.assertAlmostEqual(classifier_macs(m) / gmacs, 1.0, delta=0.03, msg=name)


class ModelCountsTest(unittest.TestCase):
    def test_per_module_report_on_meta_free_tiny(self):
        cfg = load_config("tiny")
        m = Potamoi(cfg).eval()
        macs = group_by_prefix(count_macs(m, example_inputs(cfg)), 1)
        params = param_counts(m, 1)
        for k in ("img", "rad", "txt", "mhsca", "pan", "rec", "res"):
            self.assertGreater(macs.get(k, 0), 0, k)
            self.assertGreater(params.get(k, 0), 0, k)
        self.assertEqual(sum(params.values()), n_params(m))


if __name__ == "__main__":
    unittest.main()

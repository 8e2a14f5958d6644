"""CIoU, DFL, Dice, Focal, uncertainty weighting and the REC loss on hand-computed values."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import torch  # noqa: E402

from potamoi_ref import losses as L  # noqa: E402

torch.set_num_threads(1)


class CIoUTest(unittest.TestCase):
    def test_same_aspect(self):
        # IoU 2/6, centres 1 apart, enclosing 3x2 -> 1/3 - 1/13, v = 0.
        v = L.ciou(torch.tensor([0.0, 0, 2, 2]), torch.tensor([1.0, 0, 3, 2]))
        self.assertAlmostEqual(float(v), 1 / 3 - 1 / 13, places=5)

    def test_aspect_term(self):
        # IoU 0.5, rho^2/c^2 = 1/20, v = 4/pi^2 (atan 2 - atan 1)^2, alpha = v / (v + 0.5).
        v = 4 / math.pi ** 2 * (math.atan(2) - math.atan(1)) ** 2
        expect = 0.5 - 1 / 20 - v * v / (v + 0.5)
        self.assertAlmostEqual(expect, 0.446752, places=5)
        got = L.ciou(torch.tensor([0.0, 0, 2, 2]), torch.tensor([0.0, 0, 4, 2]))
        self.assertAlmostEqual(float(got), expect, places=5)

    def test_identical_and_disjoint(self):
        b = torch.tensor([[1.0, 2, 5, 9]])
        self.assertAlmostEqual(float(L.ciou(b, b)), 1.0, places=5)
        far = L.ciou(torch.tensor([0.0, 0, 1, 1]), torch.tensor([10.0, 10, 11, 11]))
        self.assertLess(float(far), 0.0)


class DFLTest(unittest.TestCase):
    def test_uniform_logits(self):
        # CE to any bin is ln 16; weights (ceil - t) + (t - floor) = 1.
        pd = torch.zeros(1, 4, 16)
        t = torch.tensor([[3.3, 0.0, 7.5, 14.99]])
        self.assertAlmostEqual(float(L.dfl_loss(pd, t)), math.log(16), places=5)

    def test_peaked_logits(self):
        # p(bin 3) = 15/30, others 1/30 -> CE(3) = ln 2, CE(4) = ln 30; t = 3.25.
        pd = torch.zeros(1, 4, 16)
        pd[..., 3] = math.log(15)
        t = torch.full((1, 4), 3.25)
        self.assertAlmostEqual(float(L.dfl_loss(pd, t)), 0.75 * math.log(2) + 0.25 * math.log(30), places=5)

    def test_decode_and_bbox2dist(self):
        pd = torch.full((1, 64), -1e4)
        for side, k in enumerate((1, 2, 3, 4)):
            pd[0, side * 16 + k] = 0
        d = L.dfl_decode(pd, 16)
        self.assertEqual(d.tolist(), [[1.0, 2.0, 3.0, 4.0]])
        box = L.dist2bbox(d, torch.tensor([[10.0, 10.0]]))
        self.assertEqual(box.tolist(), [[9.0, 8.0, 13.0, 14.0]])
        back = L.bbox2dist(torch.tensor([[10.0, 10.0]]), torch.tensor([[0.0, 8.0, 40.0, 14.0]]), 14.99)
        self.assertAlmostEqual(back.tolist()[0][0], 10.0, places=5)
        self.assertAlmostEqual(back.tolist()[0][2], 14.99, places=5)  # clamped


class SegLossTest(unittest.TestCase):
    def setUp(self):
        # Two pixels: p = (0.5, 0.5) with target bg, p = (0.25, 0.75) with target fg.
        self.logits = torch.tensor([[0.0, 0.0], [0.0, math.log(3)]]).t().reshape(1, 2, 1, 2)
        self.target = torch.tensor([[[0, 1]]])

    def test_dice(self):
        # bg: tp 0.5, fp 0.25, fn 0.5 -> 1/1.75; fg: tp 0.75, fp 0.5, fn 0.25 -> 1.5/2.25.
        expect = 1 - (1 / 1.75 + 1.5 / 2.25) / 2
        self.assertAlmostEqual(float(L.dice_loss(self.logits, self.target)), expect, places=5)
        self.assertAlmostEqual(expect, 0.380952, places=5)

    def test_focal(self):
        expect = (0.5 * 0.25 * math.log(2) + 0.5 * 0.0625 * -math.log(0.75)) / 2
        self.assertAlmostEqual(float(L.focal_loss(self.logits, self.target)), expect, places=6)

    def test_res_loss_sums_heads_and_resizes(self):
        rl = L.ResLoss()
        one = L.dice_loss(self.logits, self.target) + L.focal_loss(self.logits, self.target)
        tot, _ = rl([self.logits, self.logits, self.logits], self.target)
        self.assertAlmostEqual(float(tot), 3 * float(one), places=5)
        small = torch.randn(2, 2, 4, 4)
        tot, _ = rl([small], torch.randint(0, 2, (2, 8, 8)))
        self.assertTrue(math.isfinite(float(tot)))


class UncertaintyTest(unittest.TestCase):
    def test_formula(self):
        u = L.UncertaintyWeighting(2)
        self.assertEqual(u.log_vars.tolist(), [0.0, 0.0])
        self.assertAlmostEqual(float(u(torch.tensor(2.0), torch.tensor(4.0))), 3.0, places=6)
        with torch.no_grad():
            u.log_vars.copy_(torch.tensor([1.0, -0.5]))
        expect = 0.5 * math.exp(-1) * 2 + 0.5 * math.exp(0.5) * 4 + 0.5 * 0.5
        self.assertAlmostEqual(float(u(torch.tensor(2.0), torch.tensor(4.0))), expect, places=5)


class RecLossTest(unittest.TestCase):
    def _feats(self, b=1):
        torch.manual_seed(0)
        return [torch.randn(b, 65, 4, 4, requires_grad=True), torch.randn(b, 65, 2, 2, requires_grad=True)]

    def test_finite_and_grad(self):
        feats = self._feats(2)
        gt = torch.tensor([[[2.0, 2.0, 20.0, 14.0], [0.0, 0.0, 0.0, 0.0]],
                           [[4.0, 4.0, 30.0, 30.0], [0.0, 0.0, 16.0, 16.0]]])
        valid = torch.tensor([[True, False], [True, True]])
        loss, parts = L.RecLoss()(feats, gt, valid, (32, 32), strides=[8, 16])
        self.assertTrue(math.isfinite(float(loss)))
        self.assertGreater(parts["num_fg"], 0)
        loss.backward()
        self.assertTrue(all(f.grad is not None and torch.isfinite(f.grad).all() for f in feats))

    def test_no_targets_is_bce_only(self):
        feats = self._feats()
        loss, parts = L.RecLoss()(feats, torch.zeros(1, 1, 4), torch.zeros(1, 1, dtype=torch.bool), (32, 32))
        logits = torch.cat([f[:, 64:].reshape(-1) for f in feats])
        bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, torch.zeros_like(logits), reduction="sum")
        self.assertAlmostEqual(float(loss), 0.5 * float(bce), places=4)
        self.assertEqual(parts["box"], 0.0)

    def test_stride_mismatch_rejected(self):
        with self.assertRaises(ValueError):
            L.RecLoss()(self._feats(), torch.zeros(1, 1, 4), torch.zeros(1, 1, dtype=torch.bool), (32, 32),
                        strides=[4, 8])

    def test_perfect_box_hand_value(self):
        # One level 2x2 at stride 16, GT covers only anchor 0 (8, 8); prediction for anchor 0
        # is exactly the GT via sharp DFL bins, conf logit 0 (score 0.5) everywhere.
        f = torch.zeros(1, 65, 2, 2)
        f[:, :64] = -30.0
        # Anchor (0.5, 0.5) in grid units; GT (0, 0)-(1.5, 1.5) grid = ltrb 0.5, 0.5, 1, 1.
        gt = [0.0, 0.0, 24.0, 24.0]
        for side, dist in enumerate((0.5, 0.5, 1.0, 1.0)):
            # expectation = dist with bins 0 and 1 weighted (1 - dist, dist)
            f[0, side * 16 + 0, 0, 0] = math.log(max(1e-12, 1 - dist)) if dist < 1 else -30.0
            f[0, side * 16 + 1, 0, 0] = math.log(dist)
        loss, parts = L.RecLoss()([f], torch.tensor([[gt]]), torch.tensor([[True]]), (32, 32))
        self.assertEqual(parts["num_fg"], 1)
        self.assertAlmostEqual(parts["box"], 0.0, places=4)
        # Target score = CIoU = 1 -> BCE = sum over 4 anchors of BCE(0, target) / 1:
        # anchor 0 target 1: ln 2; others target 0: ln 2 each -> 4 ln 2.
        self.assertAlmostEqual(parts["cls"], 4 * math.log(2), places=4)
        # DFL with targets 0.5, 0.5, 1.0, 1.0 and p = (0.5, 0.5), (0.5, 0.5), (0, 1), (0, 1):
        # sides 0, 1: 0.5 ln2 + 0.5 ln2 = ln 2; sides 2, 3: CE(bin1) = 0, CE(bin2)*0 -> 0.
        self.assertAlmostEqual(parts["dfl"], math.log(2) / 2, places=4)


class LossDecodeMetricChainTest(unittest.TestCase):
    def test_optimising_raw_head_outputs_reaches_ap_1(self):
        """The loss, the assigner, decode.py and the metrics agree on box conventions:
        gradient descent on raw head outputs (two levels, ultralytics-style init) makes the
        decoded top detections hit both GT boxes."""
        from potamoi_ref import metrics as M
        from potamoi_ref.decode import decode_boxes
        from potamoi_ref.preprocess import Geometry
        feats = [torch.zeros(1, 65, 8, 8), torch.zeros(1, 65, 4, 4)]
        for f in feats:
            f[:, :64] = 1.0
            f[:, 64] = -4.0
            f.requires_grad_(True)
        gt = torch.tensor([[[6.0, 10.0, 30.0, 40.0], [36.0, 20.0, 60.0, 36.0]]])
        rl = L.RecLoss()
        opt = torch.optim.Adam(feats, lr=0.1)
        for _ in range(120):
            loss, parts = rl(feats, gt, torch.ones(1, 2, dtype=torch.bool), (64, 64))
            opt.zero_grad()
            loss.backward()
            opt.step()
        self.assertLess(parts["box"], 0.02)
        b, s = decode_boxes([f[0].detach() for f in feats], Geometry((64, 64), (64, 64), "stretch"), 16,
                            score_thr=0.001, iou_thr=0.7, max_det=100)
        r = M.rec_metrics([(b, s, gt[0].numpy())])
        self.assertGreater(r["ap50"], 0.99)
        self.assertGreater(r["ap50_95"], 0.9)


if __name__ == "__main__":
    unittest.main()

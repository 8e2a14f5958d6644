"""TaskAlignedAssigner and make_anchors on hand-computed cases."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import torch  # noqa: E402

from potamoi_ref.assign import TaskAlignedAssigner, level_strides, make_anchors  # noqa: E402
from potamoi_ref.config import load_config  # noqa: E402

torch.set_num_threads(1)


def ciou_hand(b1, b2):
    """CIoU by the formula of spec §3 (no eps)."""
    iw = max(0.0, min(b1[2], b2[2]) - max(b1[0], b2[0]))
    ih = max(0.0, min(b1[3], b2[3]) - max(b1[1], b2[1]))
    w1, h1, w2, h2 = b1[2] - b1[0], b1[3] - b1[1], b2[2] - b2[0], b2[3] - b2[1]
    inter = iw * ih
    iou = inter / (w1 * h1 + w2 * h2 - inter)
    cw = max(b1[2], b2[2]) - min(b1[0], b2[0])
    ch = max(b1[3], b2[3]) - min(b1[1], b2[1])
    rho2 = ((b1[0] + b1[2] - b2[0] - b2[2]) ** 2 + (b1[1] + b1[3] - b2[1] - b2[3]) ** 2) / 4
    v = 4 / math.pi ** 2 * (math.atan(w2 / h2) - math.atan(w1 / h1)) ** 2
    alpha = v / (v - iou + 1)
    return iou - rho2 / (cw ** 2 + ch ** 2) - alpha * v


class MakeAnchorsTest(unittest.TestCase):
    def test_shapes_order_and_strides(self):
        pts, st = make_anchors([(2, 3), (1, 2)], [8, 16])
        self.assertEqual(tuple(pts.shape), (8, 2))
        self.assertEqual(tuple(st.shape), (8, 1))
        # Row-major, (x, y) in grid units with 0.5 offset.
        self.assertEqual(pts[:6].tolist(), [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5],
                                             [0.5, 1.5], [1.5, 1.5], [2.5, 1.5]])
        self.assertEqual(pts[6:].tolist(), [[0.5, 0.5], [1.5, 0.5]])
        self.assertEqual(st.flatten().tolist(), [8] * 6 + [16] * 2)

    def test_config_strides_option_a(self):
        cfg = load_config("nano")
        s = level_strides(cfg)
        self.assertEqual(s, [8, 16, 32, 64])
        h, w = cfg["input_size"]
        pts, _ = make_anchors([(h // x, w // x) for x in s], s)
        self.assertEqual(len(pts), sum((h // x) * (w // x) for x in s))


class AssignerTest(unittest.TestCase):
    def setUp(self):
        # One level, 4x4 grid at stride 8 on a 32x32 input; anchors at pixel centres.
        pts, st = make_anchors([(4, 4)], [8])
        self.anc = pts * st  # (4,4), (12,4), (20,4), (28,4), (4,12), ...
        far = [100.0, 100.0, 101.0, 101.0]
        self.pd = torch.tensor([far] * 16)
        self.scores = torch.full((1, 16, 1), 0.5)

    def test_single_gt_hand_values(self):
        gt = [0.0, 0.0, 16.0, 16.0]  # contains anchors 0, 1, 4, 5
        pd = self.pd.clone()
        pd[0] = torch.tensor(gt)                      # CIoU 1
        pd[1] = torch.tensor([0.0, 0.0, 16.0, 8.0])   # IoU 0.5
        pd[4] = torch.tensor([0.0, 0.0, 8.0, 16.0])   # IoU 0.5
        # pd[5] stays far away: CIoU <= 0 -> not a positive.
        a = TaskAlignedAssigner(topk=10, alpha=0.5, beta=6.0)
        labels, boxes, tsc, fg, gidx = a(self.scores, pd[None], self.anc, torch.zeros(1, 1, dtype=torch.long),
                                          torch.tensor([[gt]]), torch.tensor([[True]]))
        self.assertEqual(fg[0].nonzero().flatten().tolist(), [0, 1, 4])
        c = ciou_hand(gt, [0.0, 0.0, 16.0, 8.0])
        self.assertAlmostEqual(c, 0.5 - 16 / 512 - 0.0032480, places=5)
        # Target score = metric / max metric * max CIoU = (c / 1) ** 6.
        self.assertAlmostEqual(float(tsc[0, 0, 0]), 1.0, places=5)
        self.assertAlmostEqual(float(tsc[0, 1, 0]), c ** 6, places=5)
        self.assertAlmostEqual(float(tsc[0, 4, 0]), c ** 6, places=5)
        self.assertEqual(float(tsc[0, 5, 0]), 0.0)
        self.assertEqual(boxes[0, 1].tolist(), gt)
        self.assertEqual(labels[0, 0].item(), 0)
        self.assertEqual(labels[0, 5].item(), 1)  # background = nc

    def test_topk_limits_candidates(self):
        gt = [0.0, 0.0, 32.0, 32.0]  # all 16 anchors inside
        pd = torch.tensor([gt] * 16)
        pd[3] = torch.tensor([0.0, 0.0, 30.0, 30.0])
        sc = torch.linspace(0.1, 0.9, 16).reshape(1, 16, 1)
        a = TaskAlignedAssigner(topk=3)
        _, _, tsc, fg, _ = a(sc, pd[None], self.anc, torch.zeros(1, 1, dtype=torch.long),
                             torch.tensor([[gt]]), torch.tensor([[True]]))
        self.assertEqual(fg[0].nonzero().flatten().tolist(), [13, 14, 15])
        # Scores normalised so the best gets the best CIoU (1.0), others by sqrt(score) ratio.
        self.assertAlmostEqual(float(tsc[0, 15, 0]), 1.0, places=5)
        self.assertAlmostEqual(float(tsc[0, 13, 0]), math.sqrt(float(sc[0, 13, 0]) / 0.9), places=5)

    def test_two_gts_highest_iou_wins(self):
        g1 = [0.0, 0.0, 16.0, 16.0]   # anchors 0, 1, 4, 5
        g2 = [8.0, 0.0, 24.0, 16.0]   # anchors 1, 2, 5, 6
        pd = self.pd.clone()
        pd[0] = torch.tensor(g1)
        pd[1] = torch.tensor([0.0, 0.0, 16.0, 8.0])   # IoU 0.5 with g1, 0.2 with g2
        pd[2] = torch.tensor(g2)
        pd[4] = torch.tensor([0.0, 0.0, 8.0, 16.0])
        a = TaskAlignedAssigner(topk=10)
        _, boxes, tsc, fg, gidx = a(self.scores, pd[None], self.anc, torch.zeros(1, 2, dtype=torch.long),
                                     torch.tensor([[g1, g2]]), torch.tensor([[True, True]]))
        self.assertEqual(fg[0].nonzero().flatten().tolist(), [0, 1, 2, 4])
        self.assertEqual(gidx[0, [0, 1, 2, 4]].tolist(), [0, 0, 1, 0])
        self.assertEqual(boxes[0, 2].tolist(), g2)
        self.assertEqual(boxes[0, 1].tolist(), g1)
        self.assertAlmostEqual(float(tsc[0, 2, 0]), 1.0, places=5)

    def test_small_gt_growth_gives_a_gt_smaller_than_a_cell_its_nearest_anchor(self):
        gt = [13.0, 13.0, 17.0, 17.0]  # 4 x 4 px between the anchor centres 12 and 20
        pd = self.pd.clone()
        pd[5] = torch.tensor([10.0, 10.0, 18.0, 18.0])  # anchor (12, 12), overlapping the GT
        args = (self.scores, pd[None], self.anc, torch.zeros(1, 1, dtype=torch.long),
                torch.tensor([[gt]]), torch.tensor([[True]]))
        _, _, _, fg, _ = TaskAlignedAssigner()(*args)
        self.assertFalse(bool(fg.any()))  # ultralytics' rule: no centre inside, no anchor
        strides = torch.full((16, 1), 8.0)
        _, boxes, tsc, fg, _ = TaskAlignedAssigner(small_gt_growth=1.0)(*args, anc_strides=strides)
        self.assertEqual(fg[0].nonzero().flatten().tolist(), [5])
        self.assertEqual(boxes[0, 5].tolist(), gt)  # the target stays the GT's own box
        self.assertGreater(float(tsc[0, 5, 0]), 0.0)
        # A GT at least a cell wide keeps its own candidates: growth changes nothing.
        big = [0.0, 0.0, 16.0, 16.0]
        pd[0] = torch.tensor(big)
        grown = TaskAlignedAssigner(small_gt_growth=1.0)(
            self.scores, pd[None], self.anc, torch.zeros(1, 1, dtype=torch.long),
            torch.tensor([[big]]), torch.tensor([[True]]), anc_strides=strides)[3]
        plain = TaskAlignedAssigner()(self.scores, pd[None], self.anc, torch.zeros(1, 1, dtype=torch.long),
                                      torch.tensor([[big]]), torch.tensor([[True]]))[3]
        self.assertEqual(grown.tolist(), plain.tolist())
        with self.assertRaises(ValueError):
            TaskAlignedAssigner(small_gt_growth=1.0)(*args)  # strides are needed

    def test_small_gt_growth_only_at_the_finest_level(self):
        pts, st = make_anchors([(4, 4), (2, 2)], [8, 16])
        anc = pts * st
        gt = [13.0, 13.0, 17.0, 17.0]
        pd = torch.tensor([[10.0, 10.0, 18.0, 18.0]] * 20)
        _, _, _, fg, _ = TaskAlignedAssigner(small_gt_growth=1.0)(
            torch.full((1, 20, 1), 0.5), pd[None], anc, torch.zeros(1, 1, dtype=torch.long),
            torch.tensor([[gt]]), torch.tensor([[True]]), anc_strides=st)
        self.assertEqual(fg[0].nonzero().flatten().tolist(), [5])  # not the stride-16 anchor (8, 8)

    def test_padding_gts_are_ignored(self):
        g1 = [0.0, 0.0, 16.0, 16.0]
        pd = self.pd.clone()
        pd[0] = torch.tensor(g1)
        a = TaskAlignedAssigner()
        _, _, tsc, fg, _ = a(self.scores.repeat(2, 1, 1), pd[None].repeat(2, 1, 1), self.anc,
                             torch.zeros(2, 2, dtype=torch.long),
                             torch.tensor([[g1, [0.0, 0.0, 32.0, 32.0]], [[0.0] * 4, [0.0] * 4]]),
                             torch.tensor([[True, False], [False, False]]))
        self.assertEqual(fg[0].nonzero().flatten().tolist(), [0])
        self.assertFalse(bool(fg[1].any()))
        self.assertEqual(float(tsc[1].sum()), 0.0)


if __name__ == "__main__":
    unittest.main()

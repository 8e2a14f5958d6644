import unittest

import numpy as np
import torch

from potamoi_ref.config import load_config
from potamoi_ref.decode import decode_boxes, decode_mask, make_anchors, nms
from potamoi_ref.preprocess import (Geometry, build_rvp, parse_calib, preprocess_image, resize_image,
                                    shrink_factor)
from tests.util import cfg_with

IDENT_T = np.eye(4)


def pinhole(w0, h0, f=100.0):
    return np.array([[f, 0, w0 / 2, 0], [0, f, h0 / 2, 0], [0, 0, 1, 0]], np.float64)


class PreprocessTest(unittest.TestCase):
    def test_image_normalisation(self):
        cfg = load_config("tiny")
        rgb = np.full((50, 80, 3), (255, 0, 128), np.uint8)
        x, g = preprocess_image(rgb, cfg)
        self.assertEqual(x.shape, (3, 128, 128))
        expect = (np.array([1.0, 0.0, 128 / 255]) - cfg["image_mean"]) / cfg["image_std"]
        np.testing.assert_allclose(x[:, 10, 10], expect, rtol=1e-6)
        self.assertEqual((g.sx, g.sy), (128 / 80, 128 / 50))

    def test_letterbox_geometry(self):
        rgb = np.zeros((50, 100, 3), np.uint8)
        img, g = resize_image(rgb, (128, 128), "letterbox")
        self.assertEqual((g.nw, g.nh, g.left, g.top), (128, 64, 0, 32))
        self.assertEqual(int(img[0, 0, 0]), 114)
        u, v = g.to_orig(*g.to_input(37.0, 12.5))
        self.assertAlmostEqual(u, 37.0)
        self.assertAlmostEqual(v, 12.5)

    def test_large_frames_are_averaged_not_sampled(self):
        self.assertEqual(shrink_factor(360, 640, 256, 448), 1)
        self.assertEqual(shrink_factor(1080, 1920, 256, 448), 4)
        # Stripes of period 4 at 4x the input: bilinear alone reads source columns 4x+1 and
        # 4x+2, both bright (255 everywhere); the box average over 4 makes them grey.
        bright = np.isin(np.arange(512) % 4, (1, 2))
        rgb = np.broadcast_to((bright * 255).astype(np.uint8)[None, :, None], (512, 512, 3)).copy()
        img, _ = resize_image(rgb, (128, 128), "stretch")
        self.assertTrue(np.all(np.abs(img.astype(int) - 128) <= 1), (img.min(), img.max()))

    def test_rvp_projection_collisions_and_filtering(self):
        cfg = load_config("tiny")
        h0, w0 = 64, 256
        pm = pinhole(w0, h0)
        # Camera frame = radar frame here (identity extrinsic): z is depth.
        pts = np.array([
            [0.0, 0.0, 10.0, 1.5, 20.0],    # centre (u=128, v=32) -> col 64, row 64
            [0.0, 0.0, 5.0, -2.0, 7.0],     # same ray, closer: wins the collision
            [0.0, 0.0, 20.0, 9.0, 9.0],     # same ray, farther: loses
            [0.0, 0.0, -5.0, 1.0, 1.0],     # behind the camera: dropped
            [100.0, 0.0, 10.0, 1.0, 1.0],   # outside the image: dropped
            [-12.7, -3.1, 10.0, 0.5, 3.0],  # u = 1, v = 1 -> col 0, row 2
        ])
        rvp = build_rvp(pts, IDENT_T, pm, (h0, w0), cfg)
        np.testing.assert_allclose(rvp[:, 64, 64], [5.0, -2.0, 7.0])
        np.testing.assert_allclose(rvp[:, 2, 0], [np.linalg.norm(pts[5, :3]), 0.5, 3.0], rtol=1e-6)
        self.assertEqual(int((rvp[0] != 0).sum()), 2)
        # Explicit range column takes precedence over |xyz|.
        rvp2 = build_rvp(np.concatenate([pts[:1], [[42.0]]], 1), IDENT_T, pm, (h0, w0), cfg)
        self.assertAlmostEqual(float(rvp2[0, 64, 64]), 42.0)

    def test_rvp_nonempty_standardisation(self):
        cfg = cfg_with("tiny", **{"rvp_norm.mode": "nonempty_standardize", "rvp_norm.mean": [10.0, 0.0, 5.0],
                                  "rvp_norm.std": [2.0, 1.0, 5.0]})
        pm = pinhole(128, 128)
        rvp = build_rvp(np.array([[0.0, 0.0, 10.0, 1.0, 20.0]]), IDENT_T, pm, (128, 128), cfg)
        np.testing.assert_allclose(rvp[:, 64, 64], [0.0, 1.0, 3.0])
        self.assertEqual(int((rvp != 0).sum()), 2)  # empty pixels stay 0

    def test_parse_calib(self):
        t, p = parse_calib("t_camera_radar: " + " ".join(str(float(i)) for i in range(16)) +
                           "\nP: " + " ".join(str(float(i)) for i in range(12)) + "\n")
        self.assertEqual(t[1, 2], 6.0)
        self.assertEqual(p[2, 3], 11.0)
        # As data/calibration.cc: the name token is optional, the counts exact, 2 lines.
        numbers = lambda n: " ".join(str(float(i)) for i in range(n))
        t2, p2 = parse_calib(numbers(16) + "\n" + numbers(12) + "\n")
        np.testing.assert_array_equal(t2, t)
        np.testing.assert_array_equal(p2, p)
        for bad, why in ((numbers(20) + "\n" + numbers(12), "expected 16 numbers, got 20"),
                         (numbers(16) + "\n" + numbers(12) + "\n" + numbers(3), "got 3"),
                         (numbers(16), "expected 2 lines")):
            with self.assertRaisesRegex(ValueError, why):
                parse_calib(bad)


def rec_with_box(reg_max=16, hw=(128, 128)):
    """Zero REC outputs plus one confident box at P2 cell (y=3, x=5) with distances l,t,r,b."""
    rec = [torch.full((4 * reg_max + 1, hw[0] // s, hw[1] // s), -20.0) for s in (8, 16, 32, 64)]
    for r in rec:
        r[: 4 * reg_max] = 0.0
    dist = (2, 1, 3, 4)
    for side, d in enumerate(dist):
        rec[0][side * reg_max + d, 3, 5] = 30.0  # one-hot bin
    rec[0][4 * reg_max, 3, 5] = 5.0
    rec[0][4 * reg_max, 3, 6] = 4.0  # a second, weaker copy nearby
    for side, d in enumerate(dist):
        rec[0][side * reg_max + d, 3, 6] = 30.0
    return rec


class DecodeTest(unittest.TestCase):
    def test_anchor_order(self):
        a, s = make_anchors([(2, 3), (1, 1)], [8, 16])
        self.assertEqual(a[:4].tolist(), [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [0.5, 1.5]])
        self.assertEqual(s.tolist(), [8, 8, 8, 8, 8, 8, 16])

    def test_decode_box_and_rescale(self):
        g = Geometry((64, 256), (128, 128), "stretch")
        boxes, scores = decode_boxes(rec_with_box(), g, 16, score_thr=0.25, iou_thr=0.5)
        # Cell (5.5, 3.5) * 8 = (44, 28); box (44-16, 28-8, 44+24, 28+32) -> x * 2, y * 0.5.
        np.testing.assert_allclose(boxes[0], [56.0, 10.0, 136.0, 30.0], atol=1e-3)
        self.assertAlmostEqual(float(scores[0]), float(torch.sigmoid(torch.tensor(5.0))), places=5)
        # The copy shifted by one cell has IoU 0.8 > 0.5 and is suppressed.
        self.assertEqual(len(boxes), 1)
        boxes2, _ = decode_boxes(rec_with_box(), g, 16, score_thr=0.25, iou_thr=0.9)
        self.assertEqual(len(boxes2), 2)

    def test_max_det_cuts_the_answer_after_the_nested_suppression(self):
        # A small box (score 0.88) inside a large one (0.73) is lowered below it: the one box
        # of max_det=1 is the large one, the first of the full answer (engine.cc's pool).
        from potamoi_ref.config import NESTED_DEFAULTS
        reg_max, hw = 16, (64, 256)
        rec = [torch.full((4 * reg_max + 1, hw[0] // s, hw[1] // s), -20.0) for s in (8, 16, 32, 64)]
        for r in rec:
            r[: 4 * reg_max] = 0.0
        for (x, side, logit) in ((5, 1, 2.0), (6, 6, 1.0)):
            for k in range(4):
                rec[0][k * reg_max + side, 3, x] = 30.0
            rec[0][4 * reg_max, 3, x] = logit
        g = Geometry(hw, hw, "stretch")
        full, full_s = decode_boxes(rec, g, reg_max, score_thr=0.25, iou_thr=0.5, nested=NESTED_DEFAULTS)
        self.assertEqual(len(full), 2)
        self.assertGreater(full[0, 2] - full[0, 0], full[1, 2] - full[1, 0])  # the large box first
        one, one_s = decode_boxes(rec, g, reg_max, score_thr=0.25, iou_thr=0.5, max_det=1,
                                  nested=NESTED_DEFAULTS)
        np.testing.assert_array_equal(one, full[:1])
        np.testing.assert_array_equal(one_s, full_s[:1])

    def test_boxes_without_a_pixel_of_the_frame_are_dropped(self):
        # tests/engine/post_test.cc's BoxDecoder.BoxesWithoutAPixelOfTheFrameAreNoAnswer.
        from potamoi_ref.decode import to_original
        g = Geometry((2, 8), (32, 8), "letterbox")  # content rows 15-16
        self.assertEqual(g.top, 15)
        boxes = torch.tensor([[-4.0, 0.0, 12.0, 8.0], [0.0, 14.0, 8.0, 17.0], [2.0, 16.0, 2.0, 16.5]])
        b, s = to_original(boxes, torch.tensor([0.9, 0.8, 0.7]), g)
        np.testing.assert_allclose(b, [[0.0, 0.0, 8.0, 2.0]])  # the bar's box and the flat one go
        np.testing.assert_allclose(s, [0.8])

    def test_suppress_nested_as_the_engine(self):
        # tests/engine/post_test.cc's SuppressNested.LowersPartsOfBetterScoredObjects.
        from potamoi_ref.config import NESTED_DEFAULTS
        from potamoi_ref.decode import suppress_nested
        boxes = np.array([[0, 0, 100, 40], [10, 5, 30, 25], [200, 0, 210, 10],
                          [300, 0, 400, 40], [310, 5, 330, 25], [90, 30, 110, 50]], np.float32)
        scores = np.array([0.5, 0.8, 0.4, 0.1, 0.3, 0.45], np.float32)
        b, s = suppress_nested(boxes, scores, 0.01, **NESTED_DEFAULTS)
        np.testing.assert_allclose(s, [0.5, np.float32(0.8) * np.float32(0.6), 0.45, 0.4, 0.3, 0.1])
        self.assertEqual(b[1].tolist(), [10, 5, 30, 25])
        b, s = suppress_nested(boxes[:2], np.array([0.5, 0.2], np.float32), 0.15, **NESTED_DEFAULTS)
        self.assertEqual(len(s), 1)
        off = dict(NESTED_DEFAULTS, factor=1.0)
        self.assertEqual(suppress_nested(boxes, scores, 0.01, **off)[1].tolist(), scores.tolist())

    def test_nms_order_and_threshold(self):
        b = torch.tensor([[0, 0, 10, 10], [1, 0, 11, 10], [20, 20, 30, 30]], dtype=torch.float32)
        keep = nms(b, torch.tensor([0.5, 0.9, 0.7]), 0.5)
        self.assertEqual(keep.tolist(), [1, 2])

    def test_nms_max_keep_is_the_cut_full_result(self):
        g = torch.Generator().manual_seed(3)
        xy = torch.rand(60, 2, generator=g) * 50
        b = torch.cat([xy, xy + 5 + torch.rand(60, 2, generator=g) * 20], 1)
        s = torch.rand(60, generator=g)
        for thr in (0.3, 0.5, 0.7):
            full = nms(b, s, thr)
            self.assertEqual(nms(b, s, thr, max_keep=5).tolist(), full[:5].tolist())
            self.assertEqual(nms(b, s, thr, max_keep=1000).tolist(), full.tolist())

    def test_mask_nearest_resize(self):
        seg = torch.zeros(2, 128, 128)
        seg[1, :, 64:] = 1.0
        m = decode_mask(seg, Geometry((60, 200), (128, 128), "stretch"))
        self.assertEqual(m.shape, (60, 200))
        self.assertEqual(int(m[:, :100].max()), 0)
        self.assertEqual(int(m[:, 100:].min()), 1)

    def test_mask_threshold_on_foreground_probability(self):
        import math
        seg = torch.zeros(2, 8, 8)
        seg[1, 0, :4] = math.log(0.4 / 0.6)  # p_fg = 0.4; elsewhere p_fg = 0.5 (equal logits)
        g = Geometry((8, 8), (8, 8), "stretch")
        self.assertEqual(int(decode_mask(seg, g).sum()), 0)         # argmax: ties are background
        self.assertEqual(int(decode_mask(seg, g, 0.3).sum()), 64)   # 0.4 and 0.5 > 0.3
        self.assertEqual(int(decode_mask(seg, g, 0.45).sum()), 60)  # only the 0.5 pixels
        self.assertEqual(int(decode_mask(seg, g, 0.5).sum()), 0)


class CalibrateTest(unittest.TestCase):
    def test_best_threshold_from_histograms(self):
        from potamoi_ref import calibrate
        bins = 100
        fg = torch.zeros(bins, dtype=torch.float64)
        bg = torch.zeros(bins, dtype=torch.float64)
        fg[40] = 10   # foreground at p in (0.40, 0.41]
        bg[10] = 980  # background at p in (0.10, 0.11]
        bg[45] = 10   # some background at p in (0.45, 0.46]
        m, iou_fg, iou_bg = calibrate.miou_at(fg, bg, 0.5)
        self.assertEqual((iou_fg, iou_bg), (0.0, 990 / 1000))
        m, iou_fg, iou_bg = calibrate.miou_at(fg, bg, 0.3)
        self.assertAlmostEqual(iou_fg, 10 / 20)
        self.assertAlmostEqual(iou_bg, 980 / 990)
        t, table = calibrate.best_threshold(fg, bg)
        self.assertEqual(len(table), len(calibrate.GRID))
        self.assertIn(t, (0.15, 0.2, 0.25, 0.3, 0.35, 0.4))  # every cut in (0.11, 0.40] ties
        self.assertEqual(t, 0.15)  # the first of the tied best

    def test_best_nms_threshold_from_candidates(self):
        from potamoi_ref import calibrate

        def sample(boxes, scores, gt):  # candidates in descending score order, as nms_candidates
            b = torch.tensor(boxes, dtype=torch.float32)
            return (b, b.numpy(), np.asarray(scores, np.float32), np.asarray(gt, np.float64))
        # Sample 1: two boxes on one target, IoU 0.7 with each other; the better one matches
        # and the other is a false positive ranked above sample 2's only, weaker, match.
        one = sample([[0, 0, 10, 7], [0, 0, 10, 10]], [0.95, 0.9], [[0, 0, 10, 10]])
        two = sample([[20, 20, 30, 30]], [0.5], [[20, 20, 30, 30]])
        t, table = calibrate.best_nms_threshold([one, two])
        self.assertEqual([r[0] for r in table], list(calibrate.NMS_GRID))
        for thr, ap50, _, _ in table:  # the duplicate goes when 0.7 > thr (strictly)
            if thr < 0.7:
                self.assertAlmostEqual(ap50, 1.0, msg=thr)
            else:
                self.assertLess(ap50, 0.9, msg=thr)
        self.assertEqual(t, 0.3)  # the first of the tied best

    def test_kept_boxes_drop_boxes_without_a_pixel_after_nms(self):
        # As decode_boxes: NMS over every candidate, then the boxes without a pixel of the
        # frame (here the first, in a letterbox bar) go. They used to be dropped before, so
        # NMS's indices picked the duplicate instead of dropping it.
        from potamoi_ref import calibrate
        inp = torch.tensor([[0, 0, 10, 10], [20, 20, 30, 30], [20, 20, 30, 31]], dtype=torch.float32)
        orig = np.array([[0, 0, 0, 10], [20, 20, 30, 30], [20, 20, 30, 31]], np.float32)
        boxes, scores = calibrate.kept_boxes(inp, orig, np.array([0.8, 0.7, 0.6], np.float32),
                                             0.5, 100, None)
        np.testing.assert_array_equal(boxes, [[20, 20, 30, 30]])
        np.testing.assert_array_equal(scores, np.array([0.7], np.float32))

    def test_best_score_threshold_from_served_boxes(self):
        from potamoi_ref import calibrate

        def sample(boxes, scores, gt):
            b = torch.tensor(boxes, dtype=torch.float32)
            return (b, b.numpy(), np.asarray(scores, np.float32), np.asarray(gt, np.float64))
        # Three one-target samples: a match at 0.625 with a stray box at 0.125 beside it, a
        # match at 0.375, and a sample whose only box (0.0625) misses its target (scores
        # exact in float32, so "score > threshold" is exact on the grid).
        one = sample([[0, 0, 10, 10], [50, 50, 60, 60]], [0.625, 0.125], [[0, 0, 10, 10]])
        two = sample([[20, 20, 30, 30]], [0.375], [[20, 20, 30, 30]])
        three = sample([[70, 0, 80, 10]], [0.0625], [[0, 70, 10, 80]])
        matches = calibrate.served_matches([one, two, three], iou_thr=0.7)
        self.assertEqual([m[1].tolist() for m in matches], [[True, False], [True], [False]])
        low = calibrate.answers_at(matches, 0.05)   # all four boxes
        self.assertAlmostEqual(low["precision"], 0.5)
        self.assertAlmostEqual(low["recall"], 2 / 3)
        self.assertEqual(low["no_answer"], 0.0)
        mid = calibrate.answers_at(matches, 0.25)   # the two matches only
        self.assertAlmostEqual(mid["precision"], 1.0)
        self.assertAlmostEqual(mid["f1"], 0.8)
        self.assertAlmostEqual(mid["no_answer"], 1 / 3)
        self.assertLessEqual(mid["ap50"], low["ap50"])  # a cut never raises AP
        high = calibrate.answers_at(matches, 0.7)   # above every score: no answers
        self.assertEqual((high["recall"], high["f1"], high["no_answer"]), (0.0, 0.0, 1.0))
        t, table = calibrate.best_score_threshold(matches)
        self.assertEqual([r[0] for r in table], list(calibrate.SCORE_GRID))
        self.assertEqual(t, 0.13)  # F1 0.8 from 0.13 to 0.35: the first of the tied best


if __name__ == "__main__":
    unittest.main()

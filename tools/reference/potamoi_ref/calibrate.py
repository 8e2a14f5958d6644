"""Mask threshold calibration: the foreground-probability threshold that maximises the
dataset-level mIoU (metrics.py's definition) on a split, measured on the input-size masks.

A model's softmax can be skewed so that the argmax (threshold 0.5) is a poor decision:
the shipped nano's seg classifier has no bias and sees ReLU features, so a pixel whose
features are all zero gets p_fg = 0.5 exactly and no pixel exceeds it (docs/model-card.md).
The chosen threshold goes into the exported config (export.py --mask-threshold), where the
engine and decode.decode_mask read it.
"""

import math

import torch

from .metrics import miou_from_confusion

GRID = tuple(round(0.05 * k, 2) for k in range(1, 20))  # 0.05 .. 0.95


def probability_histograms(model, dataset, batch_size=8, bins=2000, log=None):
    """-> (fg_hist, bg_hist): counts of p_fg over the ground-truth foreground and background
    pixels of every sample, in `bins` equal bins of [0, 1]."""
    from . import data as D
    fg = torch.zeros(bins, dtype=torch.float64)
    bg = torch.zeros(bins, dtype=torch.float64)
    model.eval()
    n = len(dataset)
    with torch.no_grad():
        for start in range(0, n, batch_size):
            b = D.collate([dataset[i] for i in range(start, min(start + batch_size, n))])
            out = model(b["image"], b["rvp"], b["input_ids"], b["attention_mask"])
            p = out["seg"].float().softmax(1)[:, 1]
            gt = b["mask"].bool()
            # Bin k holds p in (k / bins, (k + 1) / bins], so "p > k / bins" is "bin >= k".
            idx = (torch.ceil(p * bins) - 1).long().clamp_(0, bins - 1)
            fg += torch.bincount(idx[gt], minlength=bins).double()
            bg += torch.bincount(idx[~gt], minlength=bins).double()
            if log and (start // batch_size) % 20 == 0:
                log(f"calibrate: {min(start + batch_size, n)}/{n}")
    return fg, bg


def miou_at(fg_hist, bg_hist, threshold):
    """(mIoU, IoU_fg, IoU_bg) of metrics.miou_from_confusion when pixels with p_fg in bins
    above `threshold` are foreground (thresholds are rounded to the bin edges); nan where
    a class has an empty union."""
    bins = fg_hist.numel()
    k = min(max(int(round(threshold * bins)), 0), bins)
    cm = [[float(bg_hist[:k].sum()), float(bg_hist[k:].sum())],   # gt background: tn, fp
          [float(fg_hist[:k].sum()), float(fg_hist[k:].sum())]]   # gt foreground: fn, tp
    r = miou_from_confusion(cm)
    return tuple(math.nan if r[key] is None else r[key]
                 for key in ("miou", "iou_foreground", "iou_background"))


def best_threshold(fg_hist, bg_hist, grid=GRID):
    """-> (threshold, table): the grid threshold of the highest mIoU (the first on ties),
    and [(threshold, miou, iou_fg, iou_bg)] for every grid value."""
    table = [(t, *miou_at(fg_hist, bg_hist, t)) for t in grid]
    best = max(table, key=lambda r: r[1])
    return best[0], table

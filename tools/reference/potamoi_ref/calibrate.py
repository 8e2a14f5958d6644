"""Calibration of a model's decoding settings on a split (the validation split, never the
test split): the mask threshold (calibrate_mask.py), the NMS IoU threshold
(calibrate_nms.py) and the serving score threshold (calibrate_score.py), all stored in the
exported config.

Mask threshold: the foreground-probability threshold that maximises the dataset-level mIoU
(metrics.py's definition) on a split, measured on the input-size masks.

A model's softmax can be skewed so that the argmax (threshold 0.5) is a poor decision:
the shipped nano's seg classifier has no bias and sees ReLU features, so a pixel whose
features are all zero gets p_fg = 0.5 exactly and no pixel exceeds it (docs/model-card.md).
The chosen threshold goes into the exported config (export.py --mask-threshold), where the
engine and decode.decode_mask read it.
"""

import math
import sys

import numpy as np
import torch

from .metrics import miou_from_confusion

GRID = tuple(round(0.05 * k, 2) for k in range(1, 20))  # 0.05 .. 0.95


def parse_and_open(tool, doc, argv=None):
    """The command line both calibration tools share: a model and the split to calibrate it
    on. -> (args, model, dataset), or None after printing the error."""
    import argparse
    from . import cache as C
    from . import data as D
    from .evaluate import load_model_any
    p = argparse.ArgumentParser(description=doc.split("\n")[0])
    p.add_argument("--checkpoint", required=True, help="training checkpoint (.pt) or .safetensors")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="val")
    p.add_argument("--cache", help="preprocessed-input cache (potamoi_ref/cache.py)")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--limit", type=int, default=0, help="only the first N samples")
    p.add_argument("--json", help="write {threshold, table} here")
    a = p.parse_args(argv)
    torch.set_num_threads(max(1, a.threads))
    try:
        if a.cache:
            C.install(a.cache, log=progress)
        model, tok = load_model_any(a.checkpoint)
        ids = D.read_split(a.data, a.split)
        ds = D.WaterVGDataset(a.data, a.split, model.cfg, tok, ids=ids[:a.limit] if a.limit else ids)
    except (D.DatasetError, ValueError, FileNotFoundError) as e:
        print(f"{tool}: error: {e}", file=sys.stderr)
        return None
    return a, model, ds


def open_with_candidates(tool, doc, argv=None):
    """parse_and_open, then one model pass keeping every sample's candidate boxes above the
    mAP protocol's score threshold (nms_candidates): what the NMS and score calibrations
    start from. -> (args, model, dataset, candidates), or None after printing the error."""
    from .evaluate import EVAL_SCORE_THR
    opened = parse_and_open(tool, doc, argv)
    if opened is None:
        return None
    a, model, ds = opened
    return a, model, ds, nms_candidates(model, ds, a.batch, EVAL_SCORE_THR, log=progress)


def write_result(path, split, samples, threshold, rows, **extra):
    """The --json file every calibration tool writes: {split, samples, threshold (the
    choice, which scripts/train-default reads), any extra keys, table: rows (dicts)}."""
    import json
    with open(path, "w") as f:
        json.dump({"split": split, "samples": samples, "threshold": threshold, **extra,
                   "table": rows}, f, indent=1)


def progress(message):
    print(message, file=sys.stderr, flush=True)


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


# NMS IoU threshold calibration: the threshold of the highest box AP50 on a split, under the
# mAP protocol's decoding (score > 0.001, at most 100 boxes). The model's boxes for one
# referred target spread wider than a well-trained detector's, so at YOLOv8's 0.7 several
# overlapping boxes survive per target and all but one count as false positives at IoU 0.5.
NMS_GRID = tuple(round(0.05 * k, 2) for k in range(6, 19))  # 0.30 .. 0.90


def nms_candidates(model, dataset, batch_size=8, score_thr=0.001, log=None):
    """-> [(the sample's candidate boxes [N, 4] in input pixels in descending score order (NMS
    runs there), the same N boxes in original pixels (clipped, none dropped), scores [N],
    ground-truth boxes)] per sample: everything NMS needs at any threshold, from one pass
    of the model."""
    from . import data as D
    from .decode import candidate_boxes, to_original_clipped
    reg_max = model.cfg["rec_head"]["reg_max"]
    out_list, n = [], len(dataset)
    model.eval()
    with torch.no_grad():
        for start in range(0, n, batch_size):
            items = [dataset[i] for i in range(start, min(start + batch_size, n))]
            b = D.collate(items)
            out = model(b["image"], b["rvp"], b["input_ids"], b["attention_mask"])
            for j, it in enumerate(items):
                boxes, scores = candidate_boxes([r[j] for r in out["rec"]], it["geometry"], reg_max,
                                                score_thr)
                order = torch.sort(scores, descending=True, stable=True).indices
                boxes, scores = boxes[order], scores[order]
                # Aligned with `boxes`: the boxes without a pixel of the frame are dropped
                # after NMS (kept_boxes), as decode_boxes does; dropping them here shifted
                # NMS's indices onto the wrong boxes.
                orig_boxes = to_original_clipped(boxes, it["geometry"])
                gt = D.gt_boxes(D.read_annotation(dataset.root, it["id"]))
                out_list.append((boxes, orig_boxes, scores.numpy().astype(np.float32), gt))
            if log and (start // batch_size) % 20 == 0:
                log(f"calibrate: {min(start + batch_size, n)}/{n}")
    return out_list


def kept_boxes(input_boxes, boxes, scores, iou_thr, max_det, nested):
    """The boxes and scores greedy NMS keeps at iou_thr, then the nested-box suppression
    (decode.suppress_nested's values, or None), cut to max_det, as decode_boxes answers."""
    from .decode import CHECKED_CANDIDATES, greedy_keep, has_area, suppress_nested
    keep = greedy_keep(input_boxes, iou_thr, max(max_det, CHECKED_CANDIDATES))
    boxes, scores = boxes[keep], scores[keep]
    inside = has_area(boxes)
    boxes, scores = boxes[inside], scores[inside]
    if nested is not None:
        boxes, scores = suppress_nested(boxes, scores, 0.0, **nested)
    return boxes[:max_det], scores[:max_det]


def box_metrics_at(candidates, iou_thr, max_det=100, nested=None):
    """{"ap50", "ap50_95", "ar50_95"} of the boxes greedy NMS keeps at iou_thr."""
    from .metrics import accumulate, evaluate_sample, summarize
    evals = []
    for input_boxes, boxes, scores, gt in candidates:
        boxes, scores = kept_boxes(input_boxes, boxes, scores, iou_thr, max_det, nested)
        evals.append(evaluate_sample(boxes.tolist(), scores.tolist(), gt))
    s = summarize(*accumulate(evals))
    return {k: s[k] for k in ("ap50", "ap50_95", "ar50_95")}


def best_nms_threshold(candidates, grid=NMS_GRID, max_det=100, nested=None):
    """-> (threshold, table): the grid threshold of the highest AP50 (the first on ties) and
    [(threshold, ap50, ap50_95, ar50_95)] for every grid value."""
    table = []
    for t in grid:
        m = box_metrics_at(candidates, t, max_det, nested)
        table.append((t, m["ap50"], m["ap50_95"], m["ar50_95"]))
    best = max(table, key=lambda r: r[1])
    return best[0], table


# Serving score threshold: what a request that names none gets. The mAP protocol keeps every
# box above 0.001 and lets the ranking decide; a service answers with a set, so its default
# is the operating point of the highest F1 at IoU 0.5 on a split (ultralytics reports the
# same F1-confidence curve). A weakly trained model's scores sit far below YOLOv8's 0.25:
# at 0.25 most prompts of the shipped nano would get no answer at all.
SCORE_GRID = (tuple(round(0.01 * k, 2) for k in range(1, 31))      # 0.01 .. 0.30
              + tuple(round(0.05 * k, 2) for k in range(7, 19)))  # 0.35 .. 0.90


def served_matches(candidates, iou_thr, max_det=100, nested=None):
    """-> [(scores [D] descending, matched [D] bool at IoU 0.5, n_gt)] per sample, for the
    boxes greedy NMS at iou_thr keeps. Greedy COCO matching takes boxes in score order and
    a box's match depends only on better boxes, so the boxes above any score threshold are a
    prefix with the same matches: one matching serves every threshold."""
    out = []
    for input_boxes, boxes, scores, gt in candidates:
        boxes, scores = kept_boxes(input_boxes, boxes, scores, iou_thr, max_det, nested)
        out.append(match_at_iou50(boxes.tolist(), scores.tolist(), gt, max_det))
    return out


def match_at_iou50(boxes, scores, gt_boxes, max_det=100):
    """-> (scores [D] descending, matched [D] bool, n_gt): one sample's boxes matched to its
    ground truth at IoU 0.5 (greedy COCO matching), the form answers_at() pools."""
    from .metrics import evaluate_sample
    e = evaluate_sample(boxes, scores, gt_boxes, iou_thrs=(0.5,), max_dets=max_det)
    if e is None:
        return np.zeros(0), np.zeros(0, bool), 0
    return e["scores"], e["matched"][0], e["n_gt"]


def answers_at(matches, threshold):
    """{"precision", "recall", "f1", "ap50", "no_answer"} when the boxes scoring above
    `threshold` are the answers (no_answer: the share of samples left without a box)."""
    from .metrics import accumulate, summarize
    tp = fp = n_gt = empty = 0
    evals = []
    for scores, matched, g in matches:
        above = scores > threshold
        tp += int(matched[above].sum())
        fp += int((~matched[above]).sum())
        n_gt += g
        empty += not above.any()
        evals.append({"scores": scores[above], "matched": matched[None, above], "n_gt": g})
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / n_gt if n_gt else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    ap50 = summarize(*accumulate(evals, iou_thrs=(0.5,)), iou_thrs=(0.5,))["ap50"]
    return {"precision": precision, "recall": recall, "f1": f1, "ap50": ap50,
            "no_answer": empty / len(matches) if matches else 0.0}


def best_score_threshold(matches, grid=SCORE_GRID):
    """-> (threshold, table): the grid threshold of the highest F1 (the first on ties) and
    [(threshold, answers_at(...))] for every grid value."""
    table = [(t, answers_at(matches, t)) for t in grid]
    best = max(table, key=lambda r: r[1]["f1"])
    return best[0], table

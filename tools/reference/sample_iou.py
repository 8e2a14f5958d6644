#!/usr/bin/python3
"""Per-prompt foreground IoU of predictions files (RefCOCO's mIoU convention; metrics.py's
mean_sample_iou), overall and by the size of the prompt's ground-truth union mask and by
its number of targets: where the pooled two-class mIoU hides the small targets.

  /usr/bin/python3 tools/reference/sample_iou.py --data DS --split test \
      --predictions A.jsonl [--predictions B.jsonl ...] [--names A B] [--json OUT]

Per prompt: IoU of the predicted union mask against the annotation's (an empty prediction
is all background; 1 when both are empty). Reported in percent: the mean, the share of
prompts at IoU 0, and at >= 0.5 and >= 0.75, and the mean per bucket.
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402

AREA_BUCKETS = ((0, 100), (100, 400), (400, 1600), (1600, 6400), (6400, None))  # pixels
TARGET_BUCKETS = ((1, 1), (2, 2), (3, None))


def sample_ious(root, split, preds):
    """-> (ious, gt_areas, n_targets) arrays over the split's samples, in split order."""
    ious, areas, counts = [], [], []
    for sid in D.read_split(root, split):
        ann = D.read_annotation(root, sid)
        gt = D.rle_decode(D.union_mask_rle(ann)).astype(bool)
        rec = preds.get(sid)
        pred = (D.rle_decode(rec["mask"]).astype(bool) if rec and rec.get("mask") is not None
                else np.zeros_like(gt))
        ious.append(M.sample_foreground_iou(M.confusion(gt, pred)))
        areas.append(int(np.count_nonzero(gt)))
        counts.append(len(D.gt_boxes(ann)))
    return np.array(ious, np.float64), np.array(areas), np.array(counts)


def _bucket_label(lo, hi, unit):
    if hi is None:
        return f">= {lo}{unit}"
    return f"{lo}{unit}" if hi == lo else f"[{lo}, {hi}){unit}"


def summarize(ious, areas, counts):
    def percent_mean(values):  # mean IoU, or share of a condition, in percent
        return float(100 * np.mean(values)) if len(values) else None

    def mean(m):
        return {"samples": int(m.sum()), "mean_iou": percent_mean(ious[m])}

    out = {"samples": len(ious), "mean_iou": percent_mean(ious), "iou_zero": percent_mean(ious == 0),
           "iou_ge_50": percent_mean(ious >= 0.5), "iou_ge_75": percent_mean(ious >= 0.75),
           "by_area": {}, "by_targets": {}}
    for lo, hi in AREA_BUCKETS:
        m = (areas >= lo) & (areas < hi) if hi is not None else areas >= lo
        out["by_area"][_bucket_label(lo, hi, " px")] = mean(m)
    for lo, hi in TARGET_BUCKETS:
        m = (counts >= lo) & (counts <= hi) if hi is not None else counts >= lo
        out["by_targets"][_bucket_label(lo, hi, "")] = mean(m)
    return out


def main(argv=None):
    args, names = parse_comparison_args(__doc__.splitlines()[0], argv)
    result = {}
    for name, path in zip(names, args.predictions):
        result[name] = summarize(*sample_ious(args.data, args.split, M.read_predictions(path)))

    def pct(v):
        return "n/a" if v is None else f"{v:.1f}"

    print(f"{'model':<16}{'samples':>8}{'IoU/sample':>11}{'IoU 0 %':>9}{'>= .5 %':>9}{'>= .75 %':>9}")
    for name, r in result.items():
        print(f"{name:<16}{r['samples']:>8}{pct(r['mean_iou']):>11}{pct(r['iou_zero']):>9}"
              f"{pct(r['iou_ge_50']):>9}{pct(r['iou_ge_75']):>9}")
    for key, title in (("by_area", "ground-truth mask area"), ("by_targets", "targets")):
        print(f"\n{title:<24}" + "".join(f"{n:>16}" for n in result))
        for bucket in next(iter(result.values()))[key]:
            cells = [f"{pct(r[key][bucket]['mean_iou'])} ({r[key][bucket]['samples']})" for r in result.values()]
            print(f"{bucket:<24}" + "".join(f"{c:>16}" for c in cells))
    write_json_if_asked(args, result)
    return result


if __name__ == "__main__":
    main()

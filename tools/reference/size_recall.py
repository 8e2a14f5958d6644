#!/usr/bin/python3
"""How box recall depends on the referred target's size: for each size bucket (square root
of the ground-truth box's area, in frame pixels), the share of targets that

  located  some predicted box, whatever its score, overlaps with IoU >= 0.5 (a ceiling for
           AP50 that no re-ranking can pass)
  top_k    one of the prompt's k best-scored boxes (k = its number of targets) overlaps with
           IoU >= 0.5, each box matched to one target (what a caller keeping k answers gets)

  /usr/bin/python3 tools/reference/size_recall.py --data DS --split test \
      --predictions P.jsonl [--predictions Q.jsonl ...] [--names P Q] [--json OUT]

Use the mAP protocol's predictions (score threshold 0.001, up to 100 boxes per prompt).
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402

EDGES = (0, 8, 16, 32, 64, float("inf"))
IOU = 0.5


def bucket_name(lo, hi):
    return f"{lo:g}-{hi:g}" if hi != float("inf") else f">={lo:g}"


def target_hits(preds, root, split):
    """-> (sample_ids, sizes, located, top_k): one entry per referred target of the split,
    in the split file's order: its sample's id, sqrt(area) in frame px and the two tests."""
    sample_ids, sizes, located, top_k = [], [], [], []
    for sid in D.read_split(root, split):
        gt = D.gt_boxes(D.read_annotation(root, sid))
        sample_ids.extend([sid] * len(gt))
        targets = sorted((preds.get(sid) or {}).get("targets", []), key=lambda t: -t["score"])
        boxes, scores = [t["box"] for t in targets], [t["score"] for t in targets]
        iou = M.box_iou_matrix(boxes, gt)
        sizes.extend(np.sqrt(np.clip((gt[:, 2] - gt[:, 0]) * (gt[:, 3] - gt[:, 1]), 0, None)))
        located.extend(iou.max(axis=0) >= IOU if len(targets) else np.zeros(len(gt), bool))
        # The k best boxes, matched one-to-one as AP50 matches them.
        k = len(gt)
        top = M.evaluate_sample(boxes[:k], scores[:k], gt, iou_thrs=(IOU,))
        top_k.extend(top["gt_matched"][0] if top is not None else np.zeros(k, bool))
    return tuple(np.asarray(v) for v in (sample_ids, sizes, located, top_k))


def size_recall(preds, root, split):
    """-> {bucket: {"targets", "share", "located", "top_k"}} (fractions)."""
    _, sizes, located, top_k = target_hits(preds, root, split)

    def summary(m):
        n = int(m.sum())
        return {"targets": n, "share": n / max(len(sizes), 1),
                "located": float(located[m].mean()) if n else None,
                "top_k": float(top_k[m].mean()) if n else None}

    out = {bucket_name(lo, hi): summary((sizes >= lo) & (sizes < hi)) for lo, hi in zip(EDGES[:-1], EDGES[1:])}
    out["all"] = summary(np.ones(len(sizes), bool))
    return out


def main(argv=None):
    a, names = parse_comparison_args(__doc__.split("\n")[0], argv)
    res = {name: size_recall(M.read_predictions(path), a.data, a.split)
           for name, path in zip(names, a.predictions)}
    pct = lambda v: "n/a" if v is None else f"{100 * v:.1f}"  # noqa: E731
    print(f"{'sqrt(area) px':14s} {'model':10s} {'targets':>7s} {'share':>6s} {'located':>8s} {'top_k':>6s}")
    for b in next(iter(res.values())):
        for name in names:
            o = res[name][b]
            print(f"{b:14s} {name:10s} {o['targets']:7d} {pct(o['share']):>6s} {pct(o['located']):>8s} "
                  f"{pct(o['top_k']):>6s}")
    write_json_if_asked(a, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())

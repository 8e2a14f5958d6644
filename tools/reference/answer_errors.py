#!/usr/bin/python3
"""What a prompt's answers are: each prompt's k best-scored boxes (k = its number of
targets, what a caller keeping k answers gets) sorted into

  right          IoU >= 0.5 with a target not matched yet (as top_k in size_recall.py)
  duplicate      IoU >= 0.5 with a target an earlier box matched
  wrong object   IoU >= 0.5 with an object of the scene that is not a target, named by the
                 first filter of the query it fails (category, color, size, region,
                 motion, speed, distance), or "ranking" when it passes them all and the
                 superlative or count chose others ("the two nearest ...")
  poor box       best overlap with a target at IoU 0.1-0.5, by the target's size
                 (sqrt(area) in frame px, size_recall.py's buckets)
  other poor     best overlap with a non-target object at IoU 0.1-0.5
  nothing        IoU < 0.1 with every object

The wrong-object kinds need the scene's `objects` and the structured `query` that
potamoi-synth writes; without them such a box counts as "other poor" or "nothing".

  /usr/bin/python3 tools/reference/answer_errors.py --data DS --split test \
      --predictions P.jsonl [--predictions Q.jsonl ...] [--names P Q] [--json OUT]
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
from size_recall import EDGES, bucket_name  # noqa: E402

MATCH_IOU = 0.5
TOUCH_IOU = 0.1
FILTERS = ("category", "color", "size", "region", "motion", "speed", "distance")
KINDS = (("right", "duplicate") + tuple(f"wrong {f}" for f in FILTERS + ("ranking",))
         + tuple(f"poor box {bucket_name(lo, hi)} px" for lo, hi in zip(EDGES[:-1], EDGES[1:]))
         + ("other poor", "nothing"))


def failed_filter(query, obj):
    """The first filter of `query` that `obj` fails (query_eval.cc's order and
    comparisons), or "ranking" when it passes them all."""
    q = query or {}
    plain = (("category", "category"), ("color", "color"), ("size", "size"),
             ("image_region", "region"), ("motion", "motion"))
    for key, name in plain:
        if key in q and obj.get(key) != q[key]:
            return name
    if "min_speed_mps" in q and not obj.get("speed_mps", 0.0) > q["min_speed_mps"]:
        return "speed"
    d = obj.get("distance_m", 0.0)
    if ("max_distance_m" in q and not d <= q["max_distance_m"]) or (
            "min_distance_m" in q and not d > q["min_distance_m"]):
        return "distance"
    return "ranking"


def size_bucket(box):
    side = float(np.sqrt(max((box[2] - box[0]) * (box[3] - box[1]), 0.0)))
    for lo, hi in zip(EDGES[:-1], EDGES[1:]):
        if lo <= side < hi:
            return bucket_name(lo, hi)
    return bucket_name(EDGES[-2], EDGES[-1])


def classify_sample(ann, pred_targets):
    """-> list of kinds, one per answer among the prompt's k best-scored boxes."""
    targets = ann["targets"]
    gt = D.gt_boxes(ann)
    k = len(targets)
    answers = sorted(pred_targets or [], key=lambda t: -t["score"])[:k]
    if not answers:
        return []
    target_ids = {t.get("instance") for t in targets}
    others = [o for o in ann.get("objects", []) if o.get("instance") not in target_ids]
    boxes = [a["box"] for a in answers]
    # The mAP protocol's one-to-one matching, as size_recall.py's top_k: the same boxes right.
    right = M.evaluate_sample(boxes, [a["score"] for a in answers], gt, iou_thrs=(MATCH_IOU,))["matched"][0]
    iou_t = M.box_iou_matrix(boxes, gt)
    iou_o = M.box_iou_matrix(boxes, [o["box"] for o in others])  # [n, 0] when there are none
    kinds = []
    for i in range(len(answers)):
        if right[i]:
            kinds.append("right")
            continue
        if iou_t[i].max() >= MATCH_IOU:
            kinds.append("duplicate")
            continue
        best_o = int(np.argmax(iou_o[i])) if len(others) else -1
        o_iou = iou_o[i, best_o] if best_o >= 0 else 0.0
        if o_iou >= MATCH_IOU:
            kinds.append("wrong " + failed_filter(ann.get("query"), others[best_o]))
        elif iou_t[i].max() >= TOUCH_IOU and iou_t[i].max() >= o_iou:
            kinds.append(f"poor box {size_bucket(gt[int(np.argmax(iou_t[i]))])} px")
        elif o_iou >= TOUCH_IOU:
            kinds.append("other poor")
        else:
            kinds.append("nothing")
    return kinds


def answer_errors(preds, root, split):
    """-> {kind: count} over the split's prompts, every kind present (0 when none)."""
    counts = dict.fromkeys(KINDS, 0)
    for sid in D.read_split(root, split):
        for kind in classify_sample(D.read_annotation(root, sid), (preds.get(sid) or {}).get("targets")):
            counts[kind] += 1
    return counts


def main(argv=None):
    a, names = parse_comparison_args(__doc__.split("\n")[0], argv)
    res = {name: answer_errors(M.read_predictions(path), a.data, a.split)
           for name, path in zip(names, a.predictions)}
    print(f"{'answer':22s} " + " ".join(f"{n:>16s}" for n in names))
    totals = {n: max(sum(res[n].values()), 1) for n in names}
    for kind in KINDS:
        cells = [f"{res[n][kind]:7d} {100 * res[n][kind] / totals[n]:7.1f}%" for n in names]
        print(f"{kind:22s} " + " ".join(f"{c:>16s}" for c in cells))
    print(f"{'answers':22s} " + " ".join(f"{sum(res[n].values()):16d}" for n in names))
    write_json_if_asked(a, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())

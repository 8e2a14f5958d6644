#!/usr/bin/python3
"""Scores a predictions file on groups of samples defined by the structured `query` of the
annotations (written by potamoi-synth): which prompts need the radar.

  /usr/bin/python3 tools/reference/query_groups.py --data DS --split test \
      --predictions FVG.jsonl [--predictions VVG.jsonl ...] [--names FVG VVG] [--json OUT]

Groups:
  distance         a max/min distance filter, or the nearest/farthest superlative
  motion           a motion filter (approaching, moving away, stationary, crossing), a
                   minimum speed, or the fastest superlative
  radar_dependent  distance or motion
  camera_only      neither (category, colour, size, image region, left/rightmost, count)
  position         an image region (left / centre / right) or the left/rightmost
                   superlative: what the position check reads
  color            a colour filter: what the colour check reads
  size             a size word (small / medium-sized / large): no check reads it; the
                   generator's size class is the object's length within its category's
                   range, which a box and a range tell apart only roughly (the boat's
                   heading sets its width in the image)
Metrics as metrics.score_predictions (AP on the group's pooled detections, mIoU on its own
confusion matrix), in percent, and size_recall.py's per-target tests: located (some box at
IoU >= 0.5, any score), top_k (one of the prompt's k best boxes), and selected = top_k /
located, the share of the targets a model can box that it also ranks among the prompt's
answers: grounding apart from detection, where a radar that helps to tell which object the
prompt means would show even when finding small objects limits AP.
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
from size_recall import target_hits  # noqa: E402

GROUPS = ("distance", "motion", "radar_dependent", "camera_only", "position", "color", "size")


def query_flags(q):
    q = q or {}
    sup = q.get("superlative", "none")
    dist = "max_distance_m" in q or "min_distance_m" in q or sup in ("nearest", "farthest")
    motion = "motion" in q or "min_speed_mps" in q or sup == "fastest"
    return {"distance": dist, "motion": motion, "radar_dependent": dist or motion,
            "camera_only": not (dist or motion),
            "position": "image_region" in q or sup in ("leftmost", "rightmost"),
            "color": "color" in q, "size": "size" in q}


def group_ids(root, split):
    ids = D.read_split(root, split)
    out = {g: [] for g in GROUPS}
    for sid in ids:
        f = query_flags(D.read_annotation(root, sid).get("query"))
        for g in GROUPS:
            if f[g]:
                out[g].append(sid)
    return out


def main(argv=None):
    a, names = parse_comparison_args(__doc__.split("\n")[0], argv)
    groups = group_ids(a.data, a.split)
    res = {}
    for name, path in zip(names, a.predictions):
        preds = M.read_predictions(path)
        hit_ids, _, hit_located, hit_top_k = target_hits(preds, a.data, a.split)
        res[name] = {}
        for g in GROUPS:
            r, _ = M.score_predictions(preds, a.data, a.split, ids=groups[g])
            res[name][g] = {k: r["overall"][k] for k in ("samples", "ground_truth", "ap50", "ap50_95", "ar50_95", "miou")}
            in_group = np.isin(hit_ids, groups[g])
            located, top_k = hit_located[in_group], hit_top_k[in_group]
            n_located = int(located.sum())
            res[name][g].update(located=float(located.mean()) if len(located) else None,
                                top_k=float(top_k.mean()) if len(top_k) else None,
                                selected=float(top_k.sum() / n_located) if n_located else None)
    pct = lambda v: "n/a" if v is None else f"{100 * v:.2f}"  # noqa: E731
    print(f"{'group':18s} {'model':10s} {'samples':>7s} {'targets':>7s} {'AP50':>7s} {'AP50-95':>7s} {'AR50-95':>7s} "
          f"{'mIoU':>7s} {'located':>7s} {'top_k':>7s} {'selected':>8s}")
    for g in GROUPS:
        for name in names:
            o = res[name][g]
            print(f"{g:18s} {name:10s} {o['samples']:7d} {o['ground_truth']:7d} {pct(o['ap50']):>7s} "
                  f"{pct(o['ap50_95']):>7s} {pct(o['ar50_95']):>7s} {pct(o['miou']):>7s} "
                  f"{pct(o['located']):>7s} {pct(o['top_k']):>7s} {pct(o['selected']):>8s}")
    write_json_if_asked(a, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())

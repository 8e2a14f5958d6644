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
Metrics as metrics.score_predictions (AP on the group's pooled detections, mIoU on its own
confusion matrix), in percent.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402

GROUPS = ("distance", "motion", "radar_dependent", "camera_only")


def query_flags(q):
    q = q or {}
    sup = q.get("superlative", "none")
    dist = "max_distance_m" in q or "min_distance_m" in q or sup in ("nearest", "farthest")
    motion = "motion" in q or "min_speed_mps" in q or sup == "fastest"
    return {"distance": dist, "motion": motion, "radar_dependent": dist or motion,
            "camera_only": not (dist or motion)}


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
        res[name] = {}
        for g in GROUPS:
            r, _ = M.score_predictions(preds, a.data, a.split, ids=groups[g])
            res[name][g] = {k: r["overall"][k] for k in ("samples", "ground_truth", "ap50", "ap50_95", "ar50_95", "miou")}
    pct = lambda v: "n/a" if v is None else f"{100 * v:.2f}"  # noqa: E731
    print(f"{'group':18s} {'model':10s} {'samples':>7s} {'targets':>7s} {'AP50':>7s} {'AP50-95':>7s} {'AR50-95':>7s} {'mIoU':>7s}")
    for g in GROUPS:
        for name in names:
            o = res[name][g]
            print(f"{g:18s} {name:10s} {o['samples']:7d} {o['ground_truth']:7d} {pct(o['ap50']):>7s} "
                  f"{pct(o['ap50_95']):>7s} {pct(o['ar50_95']):>7s} {pct(o['miou']):>7s}")
    write_json_if_asked(a, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""The daemon's position check (engine/post/position_check.h, docs/api.md) in Python,
applied to a prediction file of the daemon's answers with that check off, to choose its
values on a validation set without a daemon run per value:

  EVAL_FLAGS="--position-check off" scripts/daemon-eval MODEL DS SPLIT OFF
  /usr/bin/python3 tools/reference/position_check.py --data DS --split SPLIT \\
      --predictions OFF.jsonl [--out CHECKED.jsonl] [--sweep] [--json OUT]

Prints AP50 / AP50-95 overall and on the position prompts (query_groups.py's "position"
group: an image region or left/rightmost) without and with the check at the engine's
values; --sweep adds a grid over its three. The frame width comes from each sample's
image. Kept in step with the C++ by hand: the phrase table
tests/engine/position_check_phrases.json holds both parsers, and scripts/stage-checks
compares this file's rescoring of the check-off answers with the daemon's own.
"""

import argparse
import itertools
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
from query_groups import query_flags  # noqa: E402
from radar_check import _at, _tokens, count_before, lower_outside_order, score_groups  # noqa: E402

# engine/post/position_check.h's PositionCheckParams.
DEFAULTS = dict(mismatch_factor=0.1, order_factor=0.3, order_candidate_ratio=0.1)
_SIDES = [(("on", "the", "left"), "left"), (("on", "our", "left"), "left"),
          (("to", "the", "left"), "left"), (("to", "our", "left"), "left"),
          (("in", "the", "left"), "left"), (("on", "the", "right"), "right"),
          (("on", "our", "right"), "right"), (("to", "the", "right"), "right"),
          (("to", "our", "right"), "right"), (("in", "the", "right"), "right"),
          (("in", "the", "middle"), "center"), (("in", "the", "center"), "center"),
          (("in", "the", "centre"), "center"), (("straight", "ahead"), "center"),
          (("dead", "ahead"), "center"), (("directly", "ahead"), "center")]
_VIEW = ("view", "image", "frame", "picture", "screen", "camera", "scene")


def _about_the_frame(t, i):
    if i < len(t) and t[i] == "hand":
        i += 1
    if i < len(t) and t[i] in ("side", "part", "half"):
        i += 1
    if not (i < len(t) and t[i] == "of"):
        return True
    return i + 2 < len(t) and t[i + 1] in ("the", "our") and t[i + 2] in _VIEW


def parse(prompt):
    """-> {"side": "left" / "center" / "right" / None, "order": "leftmost" / "rightmost" /
    None, "order_count"}; ParsePositionConstraints' rules."""
    t = _tokens(prompt)
    side = None
    for i in range(len(t)):
        for words, s in _SIDES:
            if not _at(t, i, words) or _at(t, i - 1, ("not",)):
                continue
            if not _about_the_frame(t, i + len(words)):
                continue
            if side is not None and side != s:
                side = "conflict"
            elif side != "conflict":
                side = s
    c = {"side": None if side == "conflict" else side, "order": None, "order_count": 1}
    for i, w in enumerate(t):
        nxt = t[i + 1] if i + 1 < len(t) else None
        order = ("leftmost" if w == "leftmost" or (w == "left" and nxt == "most") else
                 "rightmost" if w == "rightmost" or (w == "right" and nxt == "most") else None)
        if order:
            c["order"], c["order_count"] = order, count_before(t, i) or 1
            break
    return c


def side_of(center_x, width):
    """SideOf: the third of the frame a box centre lies in."""
    return "left" if center_x < width / 3 else "right" if center_x >= 2 * width / 3 else "center"


def factors(c, targets, width, mismatch_factor, order_factor, order_candidate_ratio):
    """CheckPositions' factors: one score factor per target (dicts with score and box)."""
    bad = [c["side"] is not None and side_of(0.5 * (t["box"][0] + t["box"][2]), width) != c["side"]
           for t in targets]
    f = [mismatch_factor if b else 1.0 for b in bad]
    if c["order"]:
        sign = 1 if c["order"] == "leftmost" else -1
        lower_outside_order(targets, f, bad, c["order_count"], order_factor, order_candidate_ratio,
                            eligible=lambda t: True, key=lambda t: sign * (t["box"][0] + t["box"][2]))
    return f


def rescore(record, prompt, width, params, min_score=0.001):
    """A prediction record as the daemon would answer it with the check: scores scaled,
    sorted again, cut at min_score (the mAP protocol's, as scripts/daemon-eval asks)."""
    targets = record.get("targets") or []
    c = parse(prompt)
    if not targets or (c["side"] is None and c["order"] is None):
        return record
    f = factors(c, targets, width, **params)
    scaled = [dict(t, score=t["score"] * x) for t, x in zip(targets, f)]
    scaled.sort(key=lambda t: -t["score"])
    return dict(record, targets=[t for t in scaled if t["score"] > min_score])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", required=True, help="the daemon's answers, position check off")
    p.add_argument("--out", help="write the rescored predictions (engine's values) here")
    p.add_argument("--sweep", action="store_true", help="also a grid over the three values")
    p.add_argument("--json")
    a = p.parse_args(argv)
    try:
        preds = M.read_predictions(a.predictions)
        entries, _, _, warnings = M.sample_entries(preds, a.data, a.split)
        anns = {e["id"]: D.read_annotation(a.data, e["id"]) for e in entries}
        widths = {i: ann["image_size"][1] for i, ann in anns.items()}
    except (OSError, ValueError) as e:
        print(f"position_check.py: {e}", file=sys.stderr)
        return 1
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    position_ids = {i for i, ann in anns.items() if query_flags(ann.get("query"))["position"]}

    def run(params):
        return {i: rescore(preds[i], anns[i]["prompt"], widths[i], params)
                for i in preds if i in anns}

    rows = [("off", None, score_groups(entries, preds, position_ids))]
    checked = run(DEFAULTS)
    rows.append(("engine", DEFAULTS, score_groups(entries, checked, position_ids)))
    if a.sweep:
        for mf, of, ratio in itertools.product((0.03, 0.1, 0.2, 0.3), (0.1, 0.2, 0.3, 0.5, 1.0),
                                               (0.05, 0.1, 0.2)):
            params = dict(mismatch_factor=mf, order_factor=of, order_candidate_ratio=ratio)
            rows.append(("sweep", params, score_groups(entries, run(params), position_ids)))
    print(f"{a.split}: {len(entries)} prompts, {len(position_ids)} position prompts")
    print("           mismatch  order  ratio    AP50  AP50-95  position AP50  position AP50-95")
    for name, params, r in rows:
        v = ("", "", "") if params is None else (params["mismatch_factor"], params["order_factor"],
                                                  params["order_candidate_ratio"])
        f = [f"{r[g][k]:.2f}" if r[g][k] is not None else "n/a"
             for g in ("all", "group") for k in ("ap50", "ap50_95")]
        print(f"  {name:7s} {v[0]!s:>9} {v[1]!s:>6} {v[2]!s:>6}  "
              f"{f[0]:>6}  {f[1]:>7}  {f[2]:>13}  {f[3]:>16}")
    if a.out:
        M.write_predictions(a.out, checked.values())
    if a.json:
        with open(a.json, "w") as f:
            json.dump([dict(name=n, params=pr, **r) for n, pr, r in rows], f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""How much could the radar tell the referred targets apart? An upper-bound probe, not a
model: each predicted box's radar answer (range_m, radial_velocity_mps, from the daemon's
prediction file) is checked against the radar filters of the sample's structured `query`
(the generator's ground truth, which the service never sees), and a box that fails one
gets its score multiplied by --penalty. The filters are the ones a single radar frame can
check: max/min distance (with --slack relative tolerance) and motion approaching / moving
away / stationary from the radial velocity (stationary below 0.3 m/s as the generator's
ClassifyMotion; crossing and speed filters are left alone). Boxes without radar points
keep their score.

  /usr/bin/python3 tools/reference/radar_filter_oracle.py --data DS --split test \
      --predictions VVG.jsonl --out VVG-oracle.jsonl [--penalty 0.1] [--slack 0.1]

Then score VVG-oracle.jsonl like any prediction file (query_groups.py): the gain on
radar-dependent prompts is what a model that read the radar perfectly for these filters
would add to the same boxes.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402

STATIONARY_BELOW_MPS = 0.3


def passes(query, target, slack):
    """False when the box's radar answer contradicts one of the query's radar filters."""
    rng, vel = target.get("range_m"), target.get("radial_velocity_mps")
    if rng is None:
        return True
    if "max_distance_m" in query and rng > query["max_distance_m"] * (1 + slack):
        return False
    if "min_distance_m" in query and rng < query["min_distance_m"] * (1 - slack):
        return False
    motion = query.get("motion")
    if vel is None or motion is None:
        return True
    if motion == "approaching":
        return vel <= -STATIONARY_BELOW_MPS
    if motion == "moving_away":
        return vel >= STATIONARY_BELOW_MPS
    if motion == "stationary":
        return abs(vel) < STATIONARY_BELOW_MPS
    return True  # crossing: not told apart by one radial velocity


def apply_oracle(preds, root, ids, penalty, slack):
    """-> (new predictions dict, boxes penalised)."""
    out, penalised = {}, 0
    for sid in ids:
        rec = preds.get(sid)
        if rec is None:
            continue
        query = D.read_annotation(root, sid).get("query") or {}
        targets = []
        for t in rec["targets"]:
            t = dict(t)
            if not passes(query, t, slack):
                t["score"] *= penalty
                penalised += 1
            targets.append(t)
        out[sid] = dict(rec, targets=targets)
    return out, penalised


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--penalty", type=float, default=0.1)
    p.add_argument("--slack", type=float, default=0.1)
    a = p.parse_args(argv)
    preds = M.read_predictions(a.predictions)
    out, penalised = apply_oracle(preds, a.data, D.read_split(a.data, a.split), a.penalty, a.slack)
    M.write_predictions(a.out, out.values())
    total = sum(len(r["targets"]) for r in out.values())
    print(f"{penalised} of {total} boxes contradict their query's radar filters; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

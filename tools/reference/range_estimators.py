#!/usr/bin/python3
"""How well a per-target radar statistic recovers a target's distance, on ground truth.

For every referred target of a split, the radar points (the CSV's u, v) inside its
ground-truth box, and inside its ground-truth mask within that box, are reduced to one
range by the median of all of them (the engine before 2026-12-16) and by the nearest
cluster of at least two (engine/post/radar_cluster.cc, mirrored here); each is compared
with the object's `distance_m`. docs/engine.md (post-processing) quotes the output.

  /usr/bin/python3 tools/reference/range_estimators.py --data DATA --split test
"""

import argparse
import csv
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from potamoi_ref.data import rle_decode  # noqa: E402

GAP_M, GAP_FRACTION, MIN_RETURNS = 1.5, 0.05, 2


def nearest_cluster(ranges):
    """Median range of the nearest cluster of >= MIN_RETURNS returns (the nearest return
    when none qualifies); clusters split where sorted ranges jump by > max(GAP_M, GAP_FRACTION r)."""
    r = np.sort(np.asarray(ranges, dtype=np.float64))
    start = 0
    for i in range(1, len(r) + 1):
        if i == len(r) or r[i] - r[i - 1] > max(GAP_M, GAP_FRACTION * r[i - 1]):
            if i - start >= MIN_RETURNS:
                return float(np.median(r[start:i]))
            start = i
    return float(r[0])


ESTIMATORS = {"median of all": lambda r: float(np.median(r)), "nearest cluster": nearest_cluster}


def target_regions(root, sample_id):
    """Yields (distance_m, ranges in the mask within the box, ranges in the box) per target."""
    with open(os.path.join(root, "annotations", sample_id + ".json")) as f:
        a = json.load(f)
    objects = {o["instance"]: o for o in a.get("objects", [])}
    with open(os.path.join(root, "radar", a["frame"] + ".csv")) as f:
        rows = list(csv.DictReader(f))
    if not rows or not objects:
        return
    u = np.array([float(x["u"]) for x in rows])
    v = np.array([float(x["v"]) for x in rows])
    rng = np.array([float(x["range"]) for x in rows])
    union = rle_decode(a["mask"]).astype(bool)
    h, w = union.shape
    in_mask = union[np.clip(v.astype(int), 0, h - 1), np.clip(u.astype(int), 0, w - 1)]
    for t in a["targets"]:
        x1, y1, x2, y2 = t["box"]
        in_box = (u >= x1) & (u < x2) & (v >= y1) & (v < y2)
        yield objects[t["instance"]]["distance_m"], rng[in_box & in_mask], rng[in_box]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    args = p.parse_args(argv)
    with open(os.path.join(args.data, "splits", args.split + ".txt")) as f:
        ids = [line.strip() for line in f if line.strip()]
    errors = {(region, name): [] for region in ("mask", "box") for name in ESTIMATORS}
    for sample_id in ids:
        for distance, in_mask, in_box in target_regions(args.data, sample_id):
            for region, ranges in (("mask", in_mask), ("box", in_box)):
                if len(ranges):
                    for name, fn in ESTIMATORS.items():
                        errors[region, name].append((abs(fn(ranges) - distance), distance))
    print(f"{'region':6} {'statistic':16} {'targets':>7} {'median |err| m':>14} {'mean |err| m':>12} "
          f"{'<= 2 m':>7} {'<= 10 %':>7}")
    for (region, name), e in errors.items():
        err = np.array([x for x, _ in e])
        dist = np.array([d for _, d in e])
        print(f"{region:6} {name:16} {len(e):7d} {np.median(err):14.2f} {err.mean():12.2f} "
              f"{100 * np.mean(err <= 2):6.1f}% {100 * np.mean(err <= 0.1 * dist):6.1f}%")


if __name__ == "__main__":
    main()

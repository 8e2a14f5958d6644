#!/usr/bin/python3
"""How well a per-target radar statistic recovers a target's distance, on ground truth.

For every referred target of a split, the radar points (the CSV's u, v) inside its
ground-truth box, and inside its ground-truth mask within that box, are reduced to one
range by the median of all of them (the engine before 2026-12-16) and by the nearest
cluster of at least two (engine/post/radar_cluster.cc, mirrored here); each is compared
with the object's `distance_m`. docs/engine.md (post-processing) quotes the output.

With --predictions (the JSONL of `potamoi-client eval`), the same on predicted regions:
each ground-truth target takes the highest-scoring predicted box (score >= --min-score)
that overlaps it at IoU >= 0.5, the predicted union mask within that box, and the range the
daemon reported for it ("reported"); "mask else box" is the engine's RADAR_REGION_MASK
rule (the box's points when the mask holds none there), "box" its default. "reported"
follows the region the daemon used and is close to, not equal to, the mirror: the
engine projects the points with the calibration, the CSV has the generator's u, v.

  /usr/bin/python3 tools/reference/range_estimators.py --data DATA --split test
  /usr/bin/python3 tools/reference/range_estimators.py --data DATA --split test \
      --predictions eval/model-test.jsonl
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


def load_sample(root, sample_id):
    """(annotation, objects by instance, radar u, v, range arrays); None without radar."""
    with open(os.path.join(root, "annotations", sample_id + ".json")) as f:
        a = json.load(f)
    objects = {o["instance"]: o for o in a.get("objects", [])}
    with open(os.path.join(root, "radar", a["frame"] + ".csv")) as f:
        rows = list(csv.DictReader(f))
    if not rows or not objects:
        return None
    u = np.array([float(x["u"]) for x in rows])
    v = np.array([float(x["v"]) for x in rows])
    rng = np.array([float(x["range"]) for x in rows])
    return a, objects, u, v, rng


def in_region(u, v, box, mask):
    """(points inside the box, points inside the mask within the box) as boolean arrays."""
    x1, y1, x2, y2 = box
    in_box = (u >= x1) & (u < x2) & (v >= y1) & (v < y2)
    h, w = mask.shape
    in_mask = mask[np.clip(v.astype(int), 0, h - 1), np.clip(u.astype(int), 0, w - 1)]
    return in_box, in_box & in_mask


def target_regions(root, sample_id):
    """Yields (distance_m, ranges in the mask within the box, ranges in the box) per target."""
    sample = load_sample(root, sample_id)
    if sample is None:
        return
    a, objects, u, v, rng = sample
    union = rle_decode(a["mask"]).astype(bool)
    for t in a["targets"]:
        in_box, in_mask = in_region(u, v, t["box"], union)
        yield objects[t["instance"]]["distance_m"], rng[in_mask], rng[in_box]


def box_iou(a, b):
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def predicted_regions(root, sample_id, prediction, min_score):
    """Yields (distance_m, {region: ranges}) for each ground-truth target a predicted box
    finds; "reported" holds the daemon's range for that box (empty when it gave none)."""
    sample = load_sample(root, sample_id)
    if sample is None or "mask" not in prediction:
        return
    a, objects, u, v, rng = sample
    union = rle_decode(prediction["mask"]).astype(bool)
    found = [t for t in prediction["targets"] if t["score"] >= min_score]
    for t in a["targets"]:
        matches = [p for p in found if box_iou(p["box"], t["box"]) >= 0.5]
        if not matches:
            continue
        best = max(matches, key=lambda p: p["score"])
        in_box, in_mask = in_region(u, v, best["box"], union)
        reported = [best["range_m"]] if best.get("radar_point_count", 0) > 0 else []
        yield objects[t["instance"]]["distance_m"], {
            "mask": rng[in_mask], "box": rng[in_box],
            "mask else box": rng[in_mask] if in_mask.any() else rng[in_box],
            "reported": np.asarray(reported)}


def print_table(errors, matched=None):
    print(f"{'region':13} {'statistic':16} {'targets':>7} {'median |err| m':>14} "
          f"{'mean |err| m':>12} {'<= 2 m':>7} {'<= 10 %':>7}")
    for (region, name), e in errors.items():
        if not e:
            continue
        err = np.array([x for x, _ in e])
        dist = np.array([d for _, d in e])
        print(f"{region:13} {name:16} {len(e):7d} {np.median(err):14.2f} {err.mean():12.2f} "
              f"{100 * np.mean(err <= 2):6.1f}% {100 * np.mean(err <= 0.1 * dist):6.1f}%")
    if matched is not None:
        print(f"{matched} ground-truth targets found by a predicted box; the counts above are "
              f"those whose region holds radar points")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", help="potamoi-client eval JSONL: score predicted regions")
    p.add_argument("--min-score", type=float, default=0.25,
                   help="predicted boxes below this score are ignored (default 0.25, potamoi-client eval's "
                   "fixed radar cut; the daemon's own default is the model's score_threshold)")
    args = p.parse_args(argv)
    with open(os.path.join(args.data, "splits", args.split + ".txt")) as f:
        ids = [line.strip() for line in f if line.strip()]
    if args.predictions is None:
        errors = {(region, name): [] for region in ("mask", "box") for name in ESTIMATORS}
        for sample_id in ids:
            for distance, in_mask, in_box in target_regions(args.data, sample_id):
                for region, ranges in (("mask", in_mask), ("box", in_box)):
                    if len(ranges):
                        for name, fn in ESTIMATORS.items():
                            errors[region, name].append((abs(fn(ranges) - distance), distance))
        print_table(errors)
        return
    with open(args.predictions) as f:
        predictions = {r["id"]: r for r in map(json.loads, f)}
    errors = {("reported", "engine"): []}
    for region in ("mask", "box", "mask else box"):
        for name in ESTIMATORS:
            errors[region, name] = []
    matched = 0
    for sample_id in ids:
        if sample_id not in predictions:
            continue
        for distance, regions in predicted_regions(args.data, sample_id, predictions[sample_id],
                                                   args.min_score):
            matched += 1
            for region, ranges in regions.items():
                if not len(ranges):
                    continue
                if region == "reported":
                    errors[region, "engine"].append((abs(float(ranges[0]) - distance), distance))
                    continue
                for name, fn in ESTIMATORS.items():
                    errors[region, name].append((abs(fn(ranges) - distance), distance))
    print_table(errors, matched)


if __name__ == "__main__":
    main()

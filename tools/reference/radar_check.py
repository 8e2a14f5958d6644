#!/usr/bin/python3
"""The daemon's radar check (engine/post/radar_check.h, docs/api.md) in Python, applied to
a prediction file of the daemon's answers with the check off, to choose its values on a
validation set without a daemon run per value:

  EVAL_FLAGS="--radar-check off" scripts/daemon-eval MODEL DS SPLIT OFF
  /usr/bin/python3 tools/reference/radar_check.py --data DS --split SPLIT \\
      --predictions OFF.jsonl [--model MODEL] [--out CHECKED.jsonl] [--sweep] [--json OUT]

Prints AP50 / AP50-95 overall and on the radar-dependent prompts (query_groups.py's
groups) without and with the check at the engine's values (or MODEL's: a .safetensors
file's rec_head.radar_* keys); --sweep adds a grid over the four values; --out writes the
rescored predictions. Store chosen values with export.py --radar-check KEY=VALUE ... Kept in step with the C++ by hand:
scripts/stage-checks compares this file's rescoring of the check-off answers with the
daemon's own (AP50 within 0.05 when they agree).
"""

import argparse
import itertools
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
from potamoi_ref.config import RADAR_CHECK_DEFAULTS as DEFAULTS, radar_check_params  # noqa: E402
from query_groups import query_flags  # noqa: E402

FLOAT_MAX = 3.4028234663852886e38
_TOKEN = re.compile(r"\d+(?:\.\d+)?|[A-Za-z]+(?:/[A-Za-z]+)*")
_UNITS = {"m": 1, "meter": 1, "meters": 1, "metre": 1, "metres": 1, "km": 1000,
          "kilometer": 1000, "kilometers": 1000, "kilometre": 1000, "kilometres": 1000}
_NEGATED_UPPER = [("no", "less", "than"), ("not", "less", "than"), ("no", "closer", "than"),
                  ("no", "nearer", "than")]
_UPPER = [("within",), ("less", "than"), ("closer", "than"), ("nearer", "than"),
          ("no", "more", "than"), ("not", "more", "than"), ("no", "farther", "than"),
          ("no", "further", "than"), ("under",), ("at", "most"), ("up", "to")]
_LOWER = [("farther", "than"), ("further", "than"), ("more", "than"), ("greater", "than"),
          ("beyond",), ("over",), ("at", "least")]
_MOTION = [(("stationary",), "stationary"), (("not", "moving"), "stationary"),
           (("standing", "still"), "stationary"), (("at", "rest"), "stationary"),
           (("static",), "stationary"), (("motionless",), "stationary"),
           (("anchored",), "stationary"), (("moored",), "stationary"),
           (("approaching",), "approaching")] + [
    ((verb, word, "us"), "approaching")
    for verb in ("coming", "heading", "moving") for word in ("toward", "towards")] + [
    (("moving", "closer"), "approaching"), (("coming", "closer"), "approaching"),
    (("heading", "our", "way"), "approaching"), (("coming", "our", "way"), "approaching"),
    (("coming", "at", "us"), "approaching"), (("heading", "for", "us"), "approaching"),
    (("closing", "in"), "approaching")] + [
    ((verb, "away"), "moving_away") for verb in ("moving", "heading", "sailing", "going")] + [
    (("receding",), "moving_away")]
_COUNT_WORDS = ("one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def _tokens(prompt):
    """Numbers (float) and lower-case words, as the C++ Lex: one decimal point per number,
    '/' only between letters ("m/s"); a number too long for a float separates."""
    out = []
    for t in _TOKEN.findall(prompt):
        if t[0].isdigit():
            v = float(t)
            if v <= FLOAT_MAX:  # std::from_chars into a float fails above it
                out.append(v)
        else:
            out.append(t.lower())
    return out


def _at(t, i, words):
    return 0 <= i and i + len(words) <= len(t) and tuple(t[i:i + len(words)]) == words


def _before(t, end, options):
    return any(_at(t, end - len(w), w) for w in options)


def _is_num(x):
    return isinstance(x, float)


def _metres_per_unit(t, i):
    if i >= len(t) or _is_num(t[i]) or (i + 1 < len(t) and t[i + 1] == "per"):
        return 0
    return _UNITS.get(t[i], 0)


def parse(prompt):
    """-> {"max_range_m", "min_range_m"} (absent: none), "motion" ("approaching",
    "moving_away", "stationary" or None), "order" ("nearest", "farthest" or None),
    "order_count"; ParseRadarConstraints' rules."""
    t = _tokens(prompt)
    c = {"motion": None, "order": None, "order_count": 1}
    i = 0
    while i < len(t):
        if not _is_num(t[i]):
            i += 1
            continue
        if i + 3 < len(t) and _is_num(t[i + 2]) and (
                (t[i + 1] == "and" and _at(t, i - 1, ("between",))) or t[i + 1] == "to"):
            u = _metres_per_unit(t, i + 3)
            if u:
                c["min_range_m"] = min(t[i], t[i + 2]) * u
                c["max_range_m"] = max(t[i], t[i + 2]) * u
                i += 4
                continue
        u = _metres_per_unit(t, i + 1)
        if u:
            if _before(t, i, _NEGATED_UPPER):
                c["min_range_m"] = t[i] * u
            elif _before(t, i, _UPPER):
                c["max_range_m"] = t[i] * u
            elif _before(t, i, _LOWER):
                c["min_range_m"] = t[i] * u
        i += 1
    found = None
    for i in range(len(t)):
        for words, motion in _MOTION:
            if not _at(t, i, words):
                continue
            if motion != "stationary" and _at(t, i - 1, ("not",)):
                continue
            if words == ("approaching",) and i + 1 < len(t) and t[i + 1] in ("the", "a", "an"):
                continue
            if found is not None and found != motion:
                found = "conflict"
            elif found != "conflict":
                found = motion
    c["motion"] = None if found == "conflict" else found
    c["order"], c["order_count"] = _order(t)
    return c


def count_before(t, i):
    """CountWord of t[i - 1]: "two" or 2 -> 2 (1..100), else 0."""
    prev = t[i - 1] if i > 0 else None
    if _is_num(prev):
        return int(prev) if 1 <= prev <= 100 and prev == int(prev) else 0
    return _COUNT_WORDS.index(prev) + 1 if prev in _COUNT_WORDS else 0


def _order(t):
    for i, w in enumerate(t):
        order, last = None, i
        if w in ("nearest", "closest"):
            order = "nearest"
        elif w in ("farthest", "furthest"):
            order = "farthest"
        elif w == "most" and _at(t, i + 1, ("distant",)):
            order, last = "farthest", i + 1
        if order is None or (last + 1 < len(t) and t[last + 1] in ("to", "from")):
            continue
        return order, count_before(t, i) or 1
    return None, 1


def _contradicts(c, t, tol):
    if not t.get("radar_point_count"):
        return False
    r, v = t["range_m"], t["radial_velocity_mps"]
    if "max_range_m" in c and r > c["max_range_m"]:
        return True
    if "min_range_m" in c and r < c["min_range_m"]:
        return True
    return {"approaching": lambda: v > -tol, "moving_away": lambda: v < tol,
            "stationary": lambda: abs(v) >= tol}.get(c["motion"], lambda: False)()


def factors(c, targets, mismatch_factor, velocity_tolerance_mps, order_factor,
            order_candidate_ratio):
    """CheckRadarAnswers' factors: one score factor per target (dicts with score, radar_point_count,
    range_m, radial_velocity_mps)."""
    bad = [_contradicts(c, t, velocity_tolerance_mps) for t in targets]
    f = [mismatch_factor if b else 1.0 for b in bad]
    if c["order"]:
        sign = 1 if c["order"] == "nearest" else -1
        lower_outside_order(targets, f, bad, c["order_count"], order_factor, order_candidate_ratio,
                            eligible=lambda t: t.get("radar_point_count"),
                            key=lambda t: sign * t["range_m"])
    return f


def lower_outside_order(targets, f, bad, keep, order_factor, candidate_ratio, eligible, key):
    """engine/post/check_verdict.h's LowerOutsideOrder: scales f in place."""
    if not targets:
        return
    best = max(t["score"] * x for t, x in zip(targets, f))
    cand = [i for i, t in enumerate(targets) if eligible(t) and not bad[i]
            and t["score"] * f[i] >= candidate_ratio * best]
    cand.sort(key=lambda i: key(targets[i]))  # stable, as std::stable_sort
    for i in cand[max(keep, 1):]:
        f[i] *= order_factor


def rescore(record, prompt, params, min_score=0.001):
    """A prediction record as the daemon would answer it with the check: scores scaled,
    sorted again, cut at min_score (the mAP protocol's, as scripts/daemon-eval asks)."""
    targets = record.get("targets") or []
    c = parse(prompt)
    if not targets or (c["order"] is None and c["motion"] is None
                       and "max_range_m" not in c and "min_range_m" not in c):
        return record
    f = factors(c, targets, **params)
    scaled = [dict(t, score=t["score"] * x) for t, x in zip(targets, f)]
    scaled.sort(key=lambda t: -t["score"])
    return dict(record, targets=[t for t in scaled if t["score"] > min_score])


def score_groups(entries, records, ids, group="group"):
    """AP50 / AP50-95 in percent of records ({id: record}) on all entries and on those in ids."""
    res = {}
    for name, subset in (("all", entries), (group, [e for e in entries if e["id"] in ids])):
        use = [dict(e, dt_boxes=[t["box"] for t in records[e["id"]]["targets"]],
                    dt_scores=[t["score"] for t in records[e["id"]]["targets"]])
               if e["id"] in records else dict(e, dt_boxes=[], dt_scores=[]) for e in subset]
        o = M.score_samples(use)["overall"]
        res[name] = {k: None if o[k] is None else 100 * o[k] for k in ("ap50", "ap50_95")}
    return res


def _model_config(path):
    """The config of an exported .safetensors model."""
    from potamoi_ref.safetensors_io import load_safetensors  # imports torch: only for --model
    return json.loads(load_safetensors(path, as_torch=False)[1]["config"])


def _fmt(v):
    return "n/a" if v is None else f"{v:.2f}"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", required=True, help="the daemon's answers, radar check off")
    p.add_argument("--model", help="a .safetensors model whose radar check values to use")
    p.add_argument("--out", help="write the rescored predictions (engine's values) here")
    p.add_argument("--sweep", action="store_true", help="also a grid over the four values")
    p.add_argument("--json")
    a = p.parse_args(argv)
    try:
        preds = M.read_predictions(a.predictions)
        entries, _, _, warnings = M.sample_entries(preds, a.data, a.split)
    except (OSError, ValueError) as e:
        print(f"radar_check.py: {e}", file=sys.stderr)
        return 1
    params = DEFAULTS
    if a.model:
        try:
            params = radar_check_params(_model_config(a.model))
        except (OSError, ValueError, KeyError) as e:
            print(f"radar_check.py: --model {a.model}: {e}", file=sys.stderr)
            return 1
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    anns = {e["id"]: D.read_annotation(a.data, e["id"]) for e in entries}
    radar_ids = {i for i, ann in anns.items() if query_flags(ann.get("query"))["radar_dependent"]}

    def run(params):
        return {i: rescore(preds[i], anns[i]["prompt"], params) for i in preds if i in anns}

    rows = [("off", None, score_groups(entries, preds, radar_ids, "radar_dependent"))]
    checked = run(params)
    rows.append(("model" if a.model else "engine", params, score_groups(entries, checked, radar_ids, "radar_dependent")))
    if a.sweep:
        for mf, tol, of, ratio in itertools.product((0.03, 0.1, 0.3), (0.15, 0.3, 0.5),
                                                    (0.1, 0.3, 0.5, 1.0), (0.05, 0.1, 0.2)):
            params = dict(mismatch_factor=mf, velocity_tolerance_mps=tol, order_factor=of,
                          order_candidate_ratio=ratio)
            rows.append(("sweep", params, score_groups(entries, run(params), radar_ids, "radar_dependent")))
    print(f"{a.split}: {len(entries)} prompts, {len(radar_ids)} radar-dependent")
    print("           mismatch  v tol  order  ratio    AP50  AP50-95  radar AP50  radar AP50-95")
    for name, params, r in rows:
        v = ("", "", "", "") if params is None else (params["mismatch_factor"],
                                                      params["velocity_tolerance_mps"],
                                                      params["order_factor"],
                                                      params["order_candidate_ratio"])
        f = [_fmt(r[g][k]) for g in ("all", "radar_dependent") for k in ("ap50", "ap50_95")]
        print(f"  {name:7s} {v[0]!s:>9} {v[1]!s:>6} {v[2]!s:>6} {v[3]!s:>6}  "
              f"{f[0]:>6}  {f[1]:>7}  {f[2]:>10}  {f[3]:>13}")
    if a.out:
        M.write_predictions(a.out, checked.values())
    if a.json:
        with open(a.json, "w") as f:
            json.dump([dict(name=n, params=pr, **r) for n, pr, r in rows], f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""The daemon's radar check (engine/post/radar_check.h, docs/api.md) in Python, applied to
a prediction file of the daemon's answers with the check off, to choose its values on a
validation set without a daemon run per value:

  EVAL_FLAGS="--radar-check off" scripts/daemon-eval MODEL DS SPLIT OFF
  /usr/bin/python3 tools/reference/radar_check.py --data DS --split SPLIT \\
      --predictions OFF.jsonl [--model MODEL] [--out CHECKED.jsonl] [--sweep] [--json OUT]

Prints AP50 / AP50-95 overall and on the radar-dependent prompts (query_groups.py's
groups) without and with the check at the engine's values (or MODEL's: a .safetensors
file's rec_head.radar_* keys); --sweep adds grids over the six values; --out writes the
rescored predictions. Store chosen values with export.py --radar-check KEY=VALUE ... Kept in step with the C++ by hand:
scripts/stage-checks compares this file's rescoring of the check-off answers with the
daemon's own (AP50 within 0.05 when they agree).
"""

import itertools
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref.config import RADAR_CHECK_DEFAULTS as DEFAULTS, radar_check_params  # noqa: E402
from prompt_checks import (argument_parser, at as _at, before as _before, count_before,  # noqa: E402
                           is_num as _is_num, lower_outside_order, model_values, read_inputs,
                           report, scaled_record, score_groups, target_noun_number,
                           tokens as _tokens)
from query_groups import query_flags  # noqa: E402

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
    (("receding",), "moving_away"), (("crossing",), "crossing")] + [
    (("across", owner, what), "crossing") for owner, what in
    (("our", "bow"), ("the", "bow"), ("our", "path"), ("our", "course"))] + [
    ((verb, "our", what), "crossing") for verb, what in
    (("cross", "bow"), ("cross", "path"), ("crosses", "path"))]
_ARTICLES = ("the", "a", "an")
_FASTER = [("faster", "than"), ("quicker", "than"), ("more", "than"), ("greater", "than"),
           ("above",), ("over",), ("at", "least"), ("exceeding",)]
_SPEED_UNITS = {"m/s": 1, "mps": 1, "km/h": 1 / 3.6, "kph": 1 / 3.6,
                **{knot: 0.5144 for knot in ("knot", "knots", "kn", "kt", "kts")}}

def _metres_per_unit(t, i):
    if i >= len(t) or _is_num(t[i]) or (i + 1 < len(t) and t[i + 1] == "per"):
        return 0
    return _UNITS.get(t[i], 0)


def _mps_per_unit(t, i):
    if i < len(t) and not _is_num(t[i]) and t[i] in _SPEED_UNITS:
        return _SPEED_UNITS[t[i]]
    if _at(t, i + 1, ("per", "second")) and _UNITS.get(t[i]) == 1:
        return 1
    if _at(t, i + 1, ("per", "hour")) and _UNITS.get(t[i]) == 1000:
        return 1 / 3.6
    return 0


def parse(prompt):
    """-> {"max_range_m", "min_range_m"} (absent: none), "motion" ("approaching",
    "moving_away", "stationary", "crossing" or None), "min_speed_mps" (absent: none),
    "order" ("nearest", "farthest", "fastest" or None), "order_count";
    ParseRadarConstraints' rules."""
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
    for i in range(len(t)):
        if _is_num(t[i]) and _before(t, i, _FASTER):
            u = _mps_per_unit(t, i + 1)
            if u:
                c["min_speed_mps"] = t[i] * u
    found = None
    for i in range(len(t)):
        for words, motion in _MOTION:
            if not _at(t, i, words):
                continue
            if motion != "stationary" and _at(t, i - 1, ("not",)):
                continue
            if words == ("approaching",) and i + 1 < len(t) and t[i + 1] in _ARTICLES:
                continue
            if (words == ("crossing",) and i > 0 and t[i - 1] in _ARTICLES
                    and not (i + 1 < len(t) and target_noun_number(t[i + 1]))):
                continue  # "at the crossing": a place
            if found is not None and found != motion:
                found = "conflict"
            elif found != "conflict":
                found = motion
    c["motion"] = None if found == "conflict" else found
    c["order"], c["order_count"] = _order(t)
    return c


def _order(t):
    for i, w in enumerate(t):
        order, last = None, i
        if w in ("nearest", "closest"):
            order = "nearest"
        elif w in ("farthest", "furthest"):
            order = "farthest"
        elif w in ("fastest", "quickest", "speediest"):
            order = "fastest"
        elif w == "most" and _at(t, i + 1, ("distant",)):
            order, last = "farthest", i + 1
        if order is None or (last + 1 < len(t) and t[last + 1] in ("to", "from", "left", "right")):
            continue
        return order, count_before(t, i) or 1
    return None, 1


def _contradicts(c, t, tol, crossing_max):
    if not t.get("radar_point_count"):
        return False
    r, v = t["range_m"], t["radial_velocity_mps"]
    if "max_range_m" in c and r > c["max_range_m"]:
        return True
    if "min_range_m" in c and r < c["min_range_m"]:
        return True
    return {"approaching": lambda: v > -tol, "moving_away": lambda: v < tol,
            "stationary": lambda: abs(v) >= tol,
            "crossing": lambda: abs(v) > crossing_max}.get(c["motion"], lambda: False)()


def factors(c, targets, mismatch_factor, velocity_tolerance_mps, order_factor,
            order_candidate_ratio, slow_factor, crossing_max_radial_mps):
    """CheckRadarAnswers' factors: one score factor per target (dicts with score, radar_point_count,
    range_m, radial_velocity_mps)."""
    wants_speed = "min_speed_mps" in c or c["order"] == "fastest"
    f, bad = [], []
    for t in targets:
        if _contradicts(c, t, velocity_tolerance_mps, crossing_max_radial_mps):
            f.append(mismatch_factor)
            bad.append(True)
        elif (wants_speed and t.get("radar_point_count")
              and abs(t["radial_velocity_mps"]) < velocity_tolerance_mps):
            f.append(slow_factor)
            bad.append(True)
        else:
            f.append(1.0)
            bad.append(False)
    if c["order"]:
        key = {"nearest": lambda t: t["range_m"], "farthest": lambda t: -t["range_m"],
               "fastest": lambda t: -abs(t["radial_velocity_mps"])}[c["order"]]
        lower_outside_order(targets, f, bad, c["order_count"], order_factor, order_candidate_ratio,
                            eligible=lambda t: t.get("radar_point_count"), key=key)
    return f


def rescore(record, prompt, params, min_score=0.001):
    """A prediction record as the daemon would answer it with the check: scores scaled,
    sorted again, cut at min_score (the mAP protocol's, as scripts/daemon-eval asks)."""
    targets = record.get("targets") or []
    c = parse(prompt)
    if not targets or (c["order"] is None and c["motion"] is None and "max_range_m" not in c
                       and "min_range_m" not in c and "min_speed_mps" not in c):
        return record
    return scaled_record(record, factors(c, targets, **params), min_score)


def main(argv=None):
    a = argument_parser(__doc__, "radar check", "six").parse_args(argv)
    inputs = read_inputs(a, "radar_check.py")
    params = model_values(a, "radar_check.py", DEFAULTS, radar_check_params)
    if inputs is None or params is None:
        return 1
    preds, entries, anns = inputs
    radar_ids = {i for i, ann in anns.items() if query_flags(ann.get("query"))["radar_dependent"]}

    def run(params):
        return {i: rescore(preds[i], anns[i]["prompt"], params) for i in preds if i in anns}

    def scores(records):
        return score_groups(entries, records, radar_ids, "radar_dependent")

    checked = run(params)
    rows = [("off", None, scores(preds)), ("model" if a.model else "engine", params, scores(checked))]
    if a.sweep:
        chosen = params
        for mf, tol, of, ratio in itertools.product((0.03, 0.1, 0.3), (0.15, 0.3, 0.5),
                                                    (0.1, 0.3, 0.5, 1.0), (0.05, 0.1, 0.2)):
            params = dict(chosen, mismatch_factor=mf, velocity_tolerance_mps=tol,
                          order_factor=of, order_candidate_ratio=ratio)
            rows.append(("sweep", params, scores(run(params))))
        # The speed and crossing values, the others as chosen.
        for slow, crossing in itertools.product((0.1, 0.3, 0.5, 1.0), (0.5, 0.8, 1.2, 100)):
            params = dict(chosen, slow_factor=slow, crossing_max_radial_mps=crossing)
            rows.append(("sweep", params, scores(run(params))))
    print(f"{a.split}: {len(entries)} prompts, {len(radar_ids)} radar-dependent")
    report(a, rows, (("mismatch_factor", "mismatch"), ("velocity_tolerance_mps", "v tol"),
                     ("order_factor", "order"), ("order_candidate_ratio", "ratio"),
                     ("slow_factor", "slow"), ("crossing_max_radial_mps", "crossing")),
           "radar", checked)
    return 0


if __name__ == "__main__":
    sys.exit(main())

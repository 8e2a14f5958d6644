#!/usr/bin/python3
"""The daemon's position check (engine/post/position_check.h, docs/api.md) in Python,
applied to a prediction file of the daemon's answers with that check off, to choose its
values on a validation set without a daemon run per value:

  EVAL_FLAGS="--position-check off" scripts/daemon-eval MODEL DS SPLIT OFF
  /usr/bin/python3 tools/reference/position_check.py --data DS --split SPLIT \\
      --predictions OFF.jsonl [--model MODEL] [--out CHECKED.jsonl] [--sweep] [--json OUT]

Prints AP50 / AP50-95 overall and on the position prompts (query_groups.py's "position"
group: an image region or left/rightmost) without and with the check at the engine's
values (or MODEL's: a .safetensors file's rec_head.position_* keys); --sweep adds a grid
over its three; store chosen ones with export.py --position-check KEY=VALUE ... The frame
width comes from each sample's annotation. Kept in step with the C++ by hand: the phrase
table tests/engine/position_check_phrases.json and the word soup hold both parsers, and
scripts/stage-checks compares this file's rescoring of the check-off answers with the
daemon's own.
"""

import itertools
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref.config import POSITION_CHECK_DEFAULTS, position_check_params  # noqa: E402
from prompt_checks import (argument_parser, at, count_before, lower_outside_order,  # noqa: E402
                           model_values, read_inputs, report, scaled_record, score_groups,
                           tokens)
from query_groups import query_flags  # noqa: E402

DEFAULTS = POSITION_CHECK_DEFAULTS
_SIDE_WORDS = {"left": "left", "port": "left", "right": "right", "starboard": "right",
               "middle": "center", "center": "center", "centre": "center"}
_LATERAL = (("on", "the"), ("on", "our"), ("to", "the"), ("to", "our"), ("in", "the"),
            ("off", "the"), ("off", "our"))
_VIEW = ("view", "image", "frame", "picture", "screen", "camera", "scene")


def _phrase_start(t, i):
    """PhraseStart: where the place phrase ending with the side word t[i] starts, or None."""
    if _SIDE_WORDS[t[i]] == "center":
        return i - 2 if at(t, i - 2, ("in", "the")) else None
    nautical = t[i] in ("port", "starboard")
    end = i - 1 if not nautical and i > 0 and t[i - 1] == "far" else i
    if nautical and at(t, end - 1, ("to",)):
        return end - 1
    for w in _LATERAL:
        if not at(t, end - 2, w):
            continue
        part_of_us = i + 1 < len(t) and t[i + 1] in ("side", "bow", "beam")
        if nautical and (w[0] == "in" or not (w[1] == "our" or part_of_us)):
            return None
        return end - 2
    return None


def _ours_or_the_view(t, i):
    if i < len(t) and t[i] in ("us", "me", "our"):
        return True
    return i + 1 < len(t) and t[i] == "the" and t[i + 1] in _VIEW


def _about_the_frame(t, i):
    if i < len(t) and t[i] == "hand":
        i += 1
    if i < len(t) and t[i] in ("side", "part", "half", "bow", "beam"):
        i += 1
    return not (i < len(t) and t[i] == "of") or _ours_or_the_view(t, i + 1)


def parse(prompt):
    """-> {"side": "left" / "center" / "right" / None, "order": "leftmost" / "rightmost" /
    None, "order_count"}; ParsePositionConstraints' rules."""
    t = tokens(prompt)
    side = None

    def add(s):
        nonlocal side
        side = s if side in (None, s) else "conflict"

    for i, w in enumerate(t):
        if w == "ahead" and i > 0 and t[i - 1] in ("straight", "dead", "directly"):
            if not at(t, i - 2, ("not",)) and _about_the_frame(t, i + 1):
                add("center")
        elif isinstance(w, str) and w in _SIDE_WORDS:
            start = _phrase_start(t, i)
            if (start is not None and start > 0 and t[start - 1] in ("farthest", "furthest")):
                continue  # "farthest to the left" is an order, not the left third
            if start is not None and not at(t, start - 1, ("not",)) and _about_the_frame(t, i + 1):
                add(_SIDE_WORDS[w])
    c = {"side": None if side == "conflict" else side, "order": None, "order_count": 1}
    for i, w in enumerate(t):
        nxt = t[i + 1] if i + 1 < len(t) else None
        order = ("leftmost" if w == "leftmost" or (w == "left" and nxt == "most") else
                 "rightmost" if w == "rightmost" or (w == "right" and nxt == "most") else None)
        if w in ("farthest", "furthest"):  # "the furthest left", "farthest to the right"
            side = i + 3 if at(t, i + 1, ("to", "the")) else i + 1
            if side < len(t) and t[side] in ("left", "right"):
                order = t[side] + "most"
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
    return scaled_record(record, factors(c, targets, width, **params), min_score)


def main(argv=None):
    a = argument_parser(__doc__, "position check", "three").parse_args(argv)
    inputs = read_inputs(a, "position_check.py")
    params = model_values(a, "position_check.py", DEFAULTS, position_check_params)
    if inputs is None or params is None:
        return 1
    preds, entries, anns = inputs
    widths = {i: ann["image_size"][1] for i, ann in anns.items()}
    position_ids = {i for i, ann in anns.items() if query_flags(ann.get("query"))["position"]}

    def run(params):
        return {i: rescore(preds[i], anns[i]["prompt"], widths[i], params)
                for i in preds if i in anns}

    def scores(records):
        return score_groups(entries, records, position_ids, "position")

    checked = run(params)
    rows = [("off", None, scores(preds)), ("model" if a.model else "engine", params, scores(checked))]
    if a.sweep:
        for mf, of, ratio in itertools.product((0.03, 0.1, 0.2, 0.3), (0.1, 0.2, 0.3, 0.5, 1.0),
                                               (0.05, 0.1, 0.2)):
            params = dict(mismatch_factor=mf, order_factor=of, order_candidate_ratio=ratio)
            rows.append(("sweep", params, scores(run(params))))
    print(f"{a.split}: {len(entries)} prompts, {len(position_ids)} position prompts")
    report(a, rows, (("mismatch_factor", "mismatch"), ("order_factor", "order"),
                     ("order_candidate_ratio", "ratio")), "position", checked)
    return 0


if __name__ == "__main__":
    sys.exit(main())

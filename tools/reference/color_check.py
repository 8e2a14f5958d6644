#!/usr/bin/python3
"""The daemon's colour check (engine/post/color_check.h, docs/api.md) in Python, applied
to a prediction file of the daemon's answers with that check off, to choose its values on
a validation set without a daemon run per value:

  EVAL_FLAGS="--color-check off" scripts/daemon-eval MODEL DS SPLIT OFF
  /usr/bin/python3 tools/reference/color_check.py --data DS --split SPLIT \\
      --predictions OFF.jsonl [--model MODEL] [--out CHECKED.jsonl] [--sweep] [--json OUT]

Prints AP50 / AP50-95 overall and on the prompts that name one colour, without and with
the check at the engine's values (or MODEL's: a .safetensors file's rec_head.color_*
keys); --sweep adds a grid over its four; store chosen ones with export.py --color-check
KEY=VALUE ... The pixels are the frame resized as the engine resizes it for the model
(preprocess.resize_content, the same OpenCV calls), so the colour names match the
engine's. Kept in step with the C++ by hand: the phrase table
tests/engine/color_check_phrases.json holds both parsers, and scripts/stage-checks
compares this file's rescoring of the check-off answers with the daemon's own.
"""

import itertools
import math
import os
import sys

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.config import COLOR_CHECK_DEFAULTS, color_check_params  # noqa: E402
from potamoi_ref.preprocess import Geometry, resize_content  # noqa: E402
from prompt_checks import (argument_parser, at, model_values, read_inputs,  # noqa: E402
                           report, scaled_record, score_groups, tokens)

DEFAULTS = COLOR_CHECK_DEFAULTS
# ColorName's order (engine/post/color_check.h); 0 is "no name" (purple, pink).
NAMES = ("none", "red", "orange", "yellow", "green", "blue", "brown", "white", "grey", "black")
_WORDS = {n: n for n in NAMES[1:]} | {"gray": "grey"}
_NEGATIONS = ("not", "no", "non")
# A colour after one of these belongs to a landmark ("the boat next to the red buoy").
_RELATIONS = ("near", "next", "beside", "behind", "alongside", "with", "by", "toward", "towards",
              "past", "between", "under", "following", "than")
SHIPPED_MODEL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models",
                             "potamoi-nano.safetensors")
RING_MARGIN = 2  # content pixels added around the half-size ring on each side


def parse(prompt):
    """ParseColor: the one colour the prompt asks for, or None (none, or two that differ)."""
    t = tokens(prompt)
    found = None
    for i, w in enumerate(t):
        if w in _RELATIONS:
            break
        if w not in _WORDS or (i > 0 and t[i - 1] in _NEGATIONS):
            continue
        if found not in (None, _WORDS[w]):
            return None
        found = _WORDS[w]
    return found


def name_pixels(rgb):
    """NameColors: uint8 [H, W] of NAMES indices from uint8 RGB pixels, by OpenCV's HSV
    (H 0-179, S and V 0-255)."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    h, s, v = (hsv[..., k].astype(np.int32) for k in range(3))
    hue = np.select([(h < 6) | (h >= 165), (h < 20) & (v < 150), h < 20, h < 34, h < 85, h < 135],
                    [1, 6, 2, 3, 4, 5], 0)
    grey = np.where(v >= 175, 7, 8)
    return np.where(v < 50, 9, np.where(s < 70, grey, hue)).astype(np.uint8)


def color_hits(rgb, input_hw, mode, color):
    """The engine's colour map of a frame: (hits uint8 [h, w], scale_x, scale_y), hits = 1
    where the content pixel is named `color`."""
    g = Geometry(rgb.shape[:2], input_hw, mode)
    content = rgb if (g.nw, g.nh) == (rgb.shape[1], rgb.shape[0]) else resize_content(rgb, g.nh, g.nw)
    return (name_pixels(content) == NAMES.index(color)).astype(np.uint8), g.sx, g.sy


def _window(x1, y1, x2, y2, w, h):
    """Whole-pixel window [x0, x1) x [y0, y1) covering the rectangle, clamped to the map."""
    def clamp(v, hi):
        return min(max(v, 0), hi)
    return (clamp(math.floor(x1), w), clamp(math.floor(y1), h),
            clamp(math.ceil(x2), w), clamp(math.ceil(y2), h))


def object_shares(hits, sx, sy, boxes):
    """ObjectShare of each box (x1, y1, x2, y2 in frame pixels): the share of its pixels
    named the colour, less the share in the ring around it (the box grown by half its size
    and RING_MARGIN on each side), at least 0."""
    h, w = hits.shape
    integral = cv2.integral(hits, sdepth=cv2.CV_32S)

    def count(r):
        x0, y0, x1, y1 = r
        if x1 <= x0 or y1 <= y0:
            return 0, 0
        return (int(integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]),
                (x1 - x0) * (y1 - y0))

    out = []
    for b in boxes:
        x1, y1, x2, y2 = b[0] * sx, b[1] * sy, b[2] * sx, b[3] * sy
        gx, gy = (x2 - x1) / 2 + RING_MARGIN, (y2 - y1) / 2 + RING_MARGIN
        inner, n_inner = count(_window(x1, y1, x2, y2, w, h))
        outer, n_outer = count(_window(x1 - gx, y1 - gy, x2 + gx, y2 + gy, w, h))
        if n_inner == 0:
            out.append(0.0)
            continue
        ring = (outer - inner) / max(n_outer - n_inner, 1)
        out.append(max(0.0, inner / n_inner - ring))
    return out


def factors(shares, targets, mismatch_factor, share_ratio, min_share, candidate_ratio):
    """CheckColors' factors: the candidates (score >= candidate_ratio x the best) give the
    best share; if it is at least min_share, every target below share_ratio x it gets
    mismatch_factor (a frame too dark or grey for colours lowers nothing). The values are
    rounded to float32, as the engine holds them."""
    share_ratio, min_share, candidate_ratio = (float(np.float32(x)) for x in
                                               (share_ratio, min_share, candidate_ratio))
    scores = [np.float32(t["score"]) for t in targets]  # floats in C++: the best is a candidate
    floor = np.float32(candidate_ratio) * max(scores)  # a float product in C++
    top = max((s for s, x in zip(shares, scores) if x >= floor), default=0.0)
    if top < min_share:
        return [1.0] * len(targets)
    return [mismatch_factor if s < share_ratio * top else 1.0 for s in shares]


def rescore(record, hits_of, params, min_score=0.001):
    """A prediction record as the daemon would answer it with the check: scores scaled,
    sorted again, cut at min_score (the mAP protocol's, as scripts/daemon-eval asks).
    hits_of() gives (hits, scale_x, scale_y) or None when the prompt names no colour."""
    targets = record.get("targets") or []
    if not targets:
        return record
    m = hits_of()
    if m is None:
        return record
    shares = object_shares(*m, [t["box"] for t in targets])
    return scaled_record(record, factors(shares, targets, **params), min_score)


def main(argv=None):
    a = argument_parser(__doc__, "colour check", "four").parse_args(argv)
    inputs = read_inputs(a, "color_check.py")
    params = model_values(a, "color_check.py", DEFAULTS, color_check_params)
    if inputs is None or params is None:
        return 1
    preds, entries, anns = inputs
    input_hw, mode = model_input(a)
    maps = {}
    for i, ann in anns.items():
        color = parse(ann["prompt"])
        if color is not None and i in preds:
            rgb = D.load_image_rgb(os.path.join(a.data, "image", ann["frame"] + ".jpg"))
            maps[i] = color_hits(rgb, input_hw, mode, color)

    def run(params):
        return {i: rescore(preds[i], lambda: maps.get(i), params) for i in preds if i in anns}

    def scores(records):
        return score_groups(entries, records, set(maps), "colour")

    checked = run(params)
    rows = [("off", None, scores(preds)), ("model" if a.model else "engine", params, scores(checked))]
    if a.sweep:
        for mf, ratio, floor, cand in itertools.product((0.1, 0.3), (0.1, 0.25, 0.5),
                                                        (0.05, 0.1, 0.2), (0.1, 0.3)):
            params = dict(mismatch_factor=mf, share_ratio=ratio, min_share=floor,
                          candidate_ratio=cand)
            rows.append(("sweep", params, scores(run(params))))
    print(f"{a.split}: {len(entries)} prompts, {len(maps)} colour prompts")
    report(a, rows, (("mismatch_factor", "mismatch"), ("share_ratio", "ratio"),
                     ("min_share", "floor"), ("candidate_ratio", "cand")), "colour", checked)
    return 0


def model_input(a):
    """The input size and resize mode the engine resizes frames to: --model's, else (or
    when its config has none) the shipped model's."""
    import json
    from potamoi_ref.safetensors_io import load_safetensors

    def config(path):
        return json.loads(load_safetensors(path, as_torch=False)[1]["config"])
    cfg = config(a.model) if a.model else {}
    if "input_size" not in cfg:
        cfg = config(SHIPPED_MODEL)
    return tuple(cfg["input_size"]), cfg.get("resize", "stretch")

if __name__ == "__main__":
    sys.exit(main())

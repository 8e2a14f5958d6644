#!/usr/bin/python3
"""The daemon's count check (engine/post/count_check.h, docs/api.md) in Python, applied
to a prediction file of the daemon's answers with that check off, to choose its value on
a validation set without a daemon run per value:

  EVAL_FLAGS="--count-check off" scripts/daemon-eval MODEL DS SPLIT OFF
  /usr/bin/python3 tools/reference/count_check.py --data DS --split SPLIT \\
      --predictions OFF.jsonl [--model MODEL] [--out CHECKED.jsonl] [--sweep] [--json OUT]

Prints AP50 / AP50-95 overall and on the prompts that set a count (a singular noun, or a
number before the noun), without and with the check at the engine's value (or MODEL's:
a .safetensors file's rec_head.count_beyond_factor); --sweep adds a grid over it; store a
chosen one with export.py --count-check beyond_factor=VALUE. Kept in step with the C++
by hand: the phrase table tests/engine/count_check_phrases.json holds both parsers, and
scripts/stage-checks compares this file's rescoring of the check-off answers with the
daemon's own.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref.config import COUNT_CHECK_DEFAULTS, count_check_params  # noqa: E402
from prompt_checks import (argument_parser, count_word, model_values, read_inputs,  # noqa: E402
                           report, scaled_record, score_groups, target_noun_number, tokens)

DEFAULTS = COUNT_CHECK_DEFAULTS
COUNT_REACH = 6  # words a count may stand before its noun
_UNITS = ("m", "meter", "meters", "metre", "metres", "km", "m/s", "knots", "kn", "s", "seconds",
          "percent")


def parse(prompt):
    """ParseTargetCount: k >= 1 targets, or 0 when the prompt does not say."""
    t = tokens(prompt)
    for i, w in enumerate(t):
        number = target_noun_number(w)
        if number == 0:
            continue
        for j in range(i - 1, max(i - COUNT_REACH, 0) - 1, -1):
            nxt = t[j + 1] if j + 1 < len(t) else None
            k = count_word(t[j])
            if k > 0 and nxt != "of" and nxt not in _UNITS:
                return k
        return 1 if number > 0 else 0
    return 0


def factors(count, targets, beyond_factor):
    """CheckCount's factors: the targets after the `count` best scores (stable) get
    beyond_factor; count 0 passes them all."""
    f = [1.0] * len(targets)
    if count <= 0:
        return f
    order = sorted(range(len(targets)), key=lambda i: -targets[i]["score"])
    for i in order[count:]:
        f[i] = beyond_factor
    return f


def rescore(record, prompt, params, min_score=0.001):
    """A prediction record as the daemon would answer it with the check: scores scaled,
    sorted again, cut at min_score (the mAP protocol's, as scripts/daemon-eval asks)."""
    targets = record.get("targets") or []
    count = parse(prompt)
    if len(targets) <= count or count == 0:
        return record
    return scaled_record(record, factors(count, targets, **params), min_score)


def main(argv=None):
    a = argument_parser(__doc__, "count check", "one").parse_args(argv)
    inputs = read_inputs(a, "count_check.py")
    params = model_values(a, "count_check.py", DEFAULTS, count_check_params)
    if inputs is None or params is None:
        return 1
    preds, entries, anns = inputs
    counted = {i for i, ann in anns.items() if parse(ann["prompt"]) > 0}

    def run(params):
        return {i: rescore(preds[i], anns[i]["prompt"], params) for i in preds if i in anns}

    def scores(records):
        return score_groups(entries, records, counted, "counted")

    checked = run(params)
    rows = [("off", None, scores(preds)), ("model" if a.model else "engine", params, scores(checked))]
    if a.sweep:
        for bf in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
            params = dict(beyond_factor=bf)
            rows.append(("sweep", params, scores(run(params))))
    print(f"{a.split}: {len(entries)} prompts, {len(counted)} that set a count")
    report(a, rows, (("beyond_factor", "beyond"),), "counted", checked)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""What the Python mirrors of the daemon's prompt checks (radar_check.py,
position_check.py, color_check.py) share, as the engine's checks share
engine/post/prompt_words.h and check_verdict.h: the prompt's tokens, the order rule,
rescoring a prediction record, and the command line that scores a check on a validation
set."""

import argparse
import json
import re
import sys

from potamoi_ref import data as D
from potamoi_ref import metrics as M

FLOAT_MAX = 3.4028234663852886e38
_TOKEN = re.compile(r"\d+(?:\.\d+)?|[A-Za-z]+(?:/[A-Za-z]+)*")
# The nouns the checks know a target by (TargetNounNumber).
_NOUNS = (("boat", "boats"), ("ship", "ships"), ("vessel", "vessels"), ("buoy", "buoys"),
          ("kayak", "kayaks"), ("canoe", "canoes"), ("sailor", "sailors"), ("person", "people"),
          ("pier", "piers"), ("pillar", "pillars"), ("column", "columns"), ("barge", "barges"),
          ("freighter", "freighters"), ("motorboat", "motorboats"), ("dinghy", "dinghies"),
          ("ferry", "ferries"), ("yacht", "yachts"), ("tug", "tugs"), ("tugboat", "tugboats"),
          ("raft", "rafts"), ("boater", "boaters"), ("member", "members"),
          ("swimmer", "swimmers"), ("piece", "pieces"), ("bit", "bits"), ("bottle", "bottles"),
          ("target", "targets"), ("object", "objects"), ("man", "men"), ("woman", "women"))
_SINGULAR = frozenset(s for s, _ in _NOUNS)
_PLURAL = frozenset(p for _, p in _NOUNS)
COUNT_WORDS = ("one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def tokens(prompt):
    """Numbers (float) and lower-case words, as the C++ LexPrompt: one decimal point per
    number, '/' only between letters ("m/s"); a number too long for a float separates."""
    out = []
    for t in _TOKEN.findall(prompt):
        if t[0].isdigit():
            v = float(t)
            if v <= FLOAT_MAX:  # std::from_chars into a float fails above it
                out.append(v)
        else:
            out.append(t.lower())
    return out


def at(t, i, words):
    """t[i:i + len(words)] spells words (WordsAt)."""
    return 0 <= i and i + len(words) <= len(t) and tuple(t[i:i + len(words)]) == words


def before(t, end, options):
    """One of options ends at end (AnyBefore)."""
    return any(at(t, end - len(w), w) for w in options)


def is_num(x):
    return isinstance(x, float)


def target_noun_number(w):
    """TargetNounNumber: 1 for a singular target noun ("boat"), -1 for a plural, 0 else."""
    return 1 if w in _SINGULAR else -1 if w in _PLURAL else 0


def count_word(x):
    """CountWord: "two" or 2 -> 2 (1..100; words up to "ten"), else 0."""
    if is_num(x):
        return int(x) if 1 <= x <= 100 and x == int(x) else 0
    return COUNT_WORDS.index(x) + 1 if x in COUNT_WORDS else 0


def count_before(t, i):
    """CountWord of t[i - 1], 0 at the start."""
    return count_word(t[i - 1]) if i > 0 else 0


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


def scaled_record(record, factors, min_score):
    """The record as the daemon answers after a check: its targets' scores times factors,
    sorted again (stable), cut at min_score."""
    scaled = [dict(t, score=t["score"] * x) for t, x in zip(record["targets"], factors)]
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


def argument_parser(doc, check, n_values):
    """The options every mirror takes (--data --split --predictions --out --sweep --json)."""
    p = argparse.ArgumentParser(description=doc.split("\n")[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", required=True, help=f"the daemon's answers, {check} off")
    p.add_argument("--out", help="write the rescored predictions (engine's values) here")
    p.add_argument("--sweep", action="store_true", help=f"also a grid over the {n_values} values")
    p.add_argument("--model", help=f"a .safetensors model whose {check} values to use")
    p.add_argument("--json")
    return p


def model_values(a, script, defaults, params_of):
    """The check's values: --model's (params_of(config)) or the engine's defaults; None
    after printing why when the model cannot be read."""
    if not a.model:
        return defaults
    from potamoi_ref.safetensors_io import load_safetensors  # imports torch: only for --model
    try:
        return params_of(json.loads(load_safetensors(a.model, as_torch=False)[1]["config"]))
    except (OSError, ValueError, KeyError) as e:
        print(f"{script}: --model {a.model}: {e}", file=sys.stderr)
        return None


def read_inputs(a, script):
    """(predictions, entries, annotations) of the parsed arguments, or None after printing
    why not."""
    try:
        preds = M.read_predictions(a.predictions)
        entries, _, _, warnings = M.sample_entries(preds, a.data, a.split)
        anns = {e["id"]: D.read_annotation(a.data, e["id"]) for e in entries}
    except (OSError, ValueError) as e:
        print(f"{script}: {e}", file=sys.stderr)
        return None
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    return preds, entries, anns


def report(a, rows, values, group, checked):
    """Prints the rows (name, params or None, score_groups result) with the params named
    in values ((key, column label) pairs), then writes --out (the checked records) and
    --json."""
    heads = "".join(f" {label:>9}" for _, label in values)
    print(f"  {'':7s}{heads}    AP50  AP50-95  {group} AP50  {group} AP50-95")
    for name, params, r in rows:
        vals = "".join(f" {'' if params is None else params[k]!s:>9}" for k, _ in values)
        f = ["n/a" if r[g][k] is None else f"{r[g][k]:.2f}"
             for g in r for k in ("ap50", "ap50_95")]
        print(f"  {name:7s}{vals}  {f[0]:>6}  {f[1]:>7}  {f[2]:>{len(group) + 5}}  "
              f"{f[3]:>{len(group) + 8}}")
    if a.out:
        M.write_predictions(a.out, checked.values())
    if a.json:
        with open(a.json, "w") as f:
            json.dump([dict(name=n, params=pr, **r) for n, pr, r in rows], f, indent=1)

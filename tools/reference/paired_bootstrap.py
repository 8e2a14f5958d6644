#!/usr/bin/python3
"""How sure is a difference between two models on one split? A paired bootstrap of two
prediction files: the split's prompts are drawn with replacement, the same draw for both
models, and each draw is scored as metrics.score_predictions scores the whole split.

  /usr/bin/python3 tools/reference/paired_bootstrap.py --data DS --split val \
      --predictions A.jsonl --predictions B.jsonl [--names A B] [--resamples 1000] \
      [--seed 0] [--json OUT]

For AP50, AP50-95 (pooled over the drawn prompts, as COCO pools images) and the two-class
mIoU it prints each model's figure on the split, the difference B - A, the 2.5-97.5 %
range of that difference over the draws, and the share of draws in which B is ahead.
A range that straddles 0 means the split cannot tell the two apart: the stage
comparisons of docs/model-card.md differ by a few tenths of AP50 on 578 val prompts.
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import metrics as M  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402

FIGURES = ("ap50", "ap50_95", "miou")


def per_sample(path, root, split):
    """(COCO evaluations, confusion matrices [N, 2, 2]) of a predictions file, split order."""
    entries, _, _, _ = M.sample_entries(path, root, split)
    evals = [M.evaluate_sample(e["dt_boxes"], e["dt_scores"], e["gt_boxes"]) for e in entries]
    return evals, np.stack([e["cm"] for e in entries])


def figures(evals, cms, draw):
    """AP50, AP50-95 and mIoU of the samples at indices `draw` (repeats count again)."""
    box = M.summarize(*M.accumulate([evals[i] for i in draw]))
    mask = M.miou_from_confusion(cms[draw].sum(0))
    return {"ap50": box["ap50"], "ap50_95": box["ap50_95"], "miou": mask["miou"]}


def paired_bootstrap(a, b, resamples, seed):
    """a, b: per_sample() of two models on one split. Returns {figure: {a, b, diff,
    diff_low, diff_high, b_ahead}} with the 2.5 % and 97.5 % points of the difference."""
    n = len(a[0])
    if n == 0 or len(b[0]) != n:
        raise ValueError(f"need the same, non-empty split for both models ({n} and {len(b[0])} samples)")
    everything = np.arange(n)
    point_a, point_b = figures(*a, everything), figures(*b, everything)
    rng = np.random.default_rng(seed)
    diffs = {k: [] for k in FIGURES}
    for _ in range(resamples):
        draw = rng.integers(0, n, n)
        fa, fb = figures(*a, draw), figures(*b, draw)
        for k in FIGURES:
            if fa[k] is not None and fb[k] is not None:  # a draw without ground truth has no AP
                diffs[k].append(fb[k] - fa[k])
    out = {}
    for k in FIGURES:
        d = np.asarray(diffs[k])
        defined = point_a[k] is not None and point_b[k] is not None and d.size > 0
        out[k] = {"a": point_a[k], "b": point_b[k],
                  "diff": point_b[k] - point_a[k] if defined else None,
                  "diff_low": float(np.percentile(d, 2.5)) if defined else None,
                  "diff_high": float(np.percentile(d, 97.5)) if defined else None,
                  "b_ahead": float(np.mean(d > 0)) if defined else None,
                  "resamples": int(d.size)}
    return out


def main(argv=None):
    def options(p):
        p.add_argument("--resamples", type=int, default=1000)
        p.add_argument("--seed", type=int, default=0)

    a, names = parse_comparison_args(__doc__.split("\n")[0], argv, options)
    if len(a.predictions) != 2:
        print(f"paired_bootstrap: error: give exactly two --predictions files, got {len(a.predictions)}",
              file=sys.stderr)
        return 2
    if a.resamples < 1:
        print("paired_bootstrap: error: --resamples must be at least 1", file=sys.stderr)
        return 2
    try:
        models = [per_sample(p, a.data, a.split) for p in a.predictions]
        res = paired_bootstrap(models[0], models[1], a.resamples, a.seed)
    except (ValueError, OSError) as e:  # a malformed predictions file, an empty or missing split
        print(f"paired_bootstrap: error: {e}", file=sys.stderr)
        return 1
    pct = lambda v: "n/a" if v is None else f"{100 * v:+.2f}"  # noqa: E731
    share = lambda v: "n/a" if v is None else f"{100 * v:.1f} %"  # noqa: E731
    point = lambda v: "n/a" if v is None else f"{100 * v:.2f}"  # noqa: E731
    print(f"{a.split}: {len(models[0][0])} prompts, {a.resamples} paired draws; A = {names[0]}, B = {names[1]}")
    print(f"{'figure':8s} {'A':>7s} {'B':>7s} {'B - A':>7s} {'95 % range of B - A':>20s} {'B ahead':>8s}")
    for k in FIGURES:
        r = res[k]
        print(f"{k:8s} {point(r['a']):>7s} {point(r['b']):>7s} {pct(r['diff']):>7s} "
              f"{pct(r['diff_low']):>9s} .. {pct(r['diff_high']):>7s} {share(r['b_ahead']):>8s}")
    write_json_if_asked(a, {"a": names[0], "b": names[1], "split": a.split, "samples": len(models[0][0]),
                            "resamples": a.resamples, "seed": a.seed, "figures": res})
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""What a client that names no score threshold gets from the server: precision, recall and
F1 at IoU 0.5, the AP50 of those answers and the share of prompts left without a box, at
each score threshold asked for (e.g. the model's serving threshold).

  /usr/bin/python3 tools/reference/served_answers.py --data DS --split test \
      --predictions P.jsonl [--predictions Q.jsonl ...] [--names P Q] \
      --thresholds 0.15 0.25 [--best] [--json OUT]

It cuts the mAP protocol's prediction files (potamoi-client eval --score-threshold 0.001,
the server's NMS) at each threshold: the boxes above a threshold do not depend on who cuts
them, so one evaluation run gives the server's answers at every threshold. Matching is
calibrate_score.py's (greedy COCO matching at IoU 0.5, at most 100 boxes a prompt), which
chose the threshold on the validation split; this scores it on any other split.

--best also picks, per file, calibrate_score.py's grid threshold of the highest F1 (the
first on ties): the serving threshold of the daemon's own answers, post-processing
included (its radar check, which the Python reference does not run), on a validation set.
Its row is printed and stored under "best" in the JSON.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
from potamoi_ref.calibrate import answers_at, best_score_threshold, match_at_iou50  # noqa: E402
from potamoi_ref.compare_cli import parse_comparison_args, write_json_if_asked  # noqa: E402


def prompt_matches(preds, root, split, max_det=100):
    """-> [(scores [D] descending, matched [D] at IoU 0.5, n_gt)] per sample of the split,
    in split order; a sample without a prediction has no boxes."""
    out = []
    for sid in D.read_split(root, split):
        targets = (preds.get(sid) or {}).get("targets") or []
        out.append(match_at_iou50([t["box"] for t in targets], [t["score"] for t in targets],
                                  D.gt_boxes(D.read_annotation(root, sid)), max_det))
    return out


def _percent(answers):
    return {k: 100 * v for k, v in answers.items()}


def served_answers(preds, root, split, thresholds, best=False):
    """-> {threshold (str): answers_at(...) in percent} for one predictions dict, plus
    "best": {"threshold", answers in percent} with best=True."""
    matches = prompt_matches(preds, root, split)
    out = {f"{t:g}": _percent(answers_at(matches, t)) for t in thresholds}
    if best:
        t, table = best_score_threshold(matches)
        out["best"] = dict(threshold=t, **_percent(dict(table)[t]))
    return out


def main(argv=None):
    def add_thresholds(p):
        p.add_argument("--thresholds", type=float, nargs="*", default=[],
                       help="score thresholds; a box is an answer when its score is above")
        p.add_argument("--best", action="store_true",
                       help="also pick the threshold of the highest F1 (calibrate_score.py's grid)")
    args, names = parse_comparison_args(__doc__.split("\n\n")[0], argv, add_thresholds)
    if not args.thresholds and not args.best:
        print("served_answers.py: give --thresholds, --best or both", file=sys.stderr)
        return 2
    result = {}
    for name, path in zip(names, args.predictions):
        result[name] = served_answers(M.read_predictions(path), args.data, args.split,
                                      args.thresholds, args.best)
        print(f"{name} on {args.split}:")
        print("  threshold  precision  recall    F1    AP50  prompts without a box")
        for t, r in result[name].items():
            label = f"{r['threshold']:g} best" if t == "best" else t
            print(f"  {label:>9}  {r['precision']:9.1f}  {r['recall']:6.1f}  {r['f1']:5.1f}  "
                  f"{r['ap50']:6.2f}  {r['no_answer']:6.1f} %")
    write_json_if_asked(args, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())

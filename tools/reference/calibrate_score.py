#!/usr/bin/python3
"""Picks the serving score threshold of a model on a split (default val): the one of the
highest F1 at IoU 0.5 for the boxes the service returns (the model's NMS, at most 100), and
prints the table (potamoi_ref/calibrate.py). Export with it:

  /usr/bin/python3 tools/reference/calibrate_score.py --checkpoint MODEL --data DS \\
      [--split val] [--cache DS_cache_256x448] [--json OUT.json]
  /usr/bin/python3 tools/reference/export.py --checkpoint MODEL --score-threshold T ...

MODEL is a training checkpoint (.pt) or an exported .safetensors file; calibrate the NMS
threshold first (calibrate_nms.py), since the boxes NMS keeps are the ones scored here.
Requests that name a score threshold are unaffected; evaluations (potamoi-client eval,
scripts/daemon-eval) keep the mAP protocol's 0.001.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import calibrate  # noqa: E402
from potamoi_ref.config import nested_params, nms_iou_threshold, score_threshold  # noqa: E402
from potamoi_ref.evaluate import EVAL_MAX_DET  # noqa: E402


def main(argv=None):
    opened = calibrate.open_with_candidates("calibrate_score", __doc__, argv)
    if opened is None:
        return 1
    a, model, ds, candidates = opened
    matches = calibrate.served_matches(candidates, nms_iou_threshold(model.cfg), EVAL_MAX_DET,
                                       nested_params(model.cfg))
    t, table = calibrate.best_score_threshold(matches)
    current = score_threshold(model.cfg)
    if not any(row[0] == current for row in table):
        table = sorted(table + [(current, calibrate.answers_at(matches, current))])
    print(f"{a.split}: {len(ds)} samples, NMS IoU {nms_iou_threshold(model.cfg):.2f}; "
          "score  precision  recall  F1  AP50  no answer")
    for thr, m in table:
        mark = "  <- best" if thr == t else ("  <- the model's now" if thr == current else "")
        print(f"  {thr:.2f}  {100 * m['precision']:.1f}  {100 * m['recall']:.1f}  "
              f"{100 * m['f1']:.1f}  {100 * m['ap50']:.2f}  {100 * m['no_answer']:.1f} %{mark}")
    best = dict(table)[t]
    print(f"best score threshold {t:.2f} (F1 {100 * best['f1']:.1f}, precision "
          f"{100 * best['precision']:.1f}, recall {100 * best['recall']:.1f}; the model's now: "
          f"{current:.2f})")
    if a.json:
        calibrate.write_result(a.json, a.split, len(ds), t,
                               [dict(threshold=thr, **m) for thr, m in table],
                               nms_iou_threshold=nms_iou_threshold(model.cfg))
    return 0


if __name__ == "__main__":
    sys.exit(main())

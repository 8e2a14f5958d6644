#!/usr/bin/python3
"""Picks the NMS IoU threshold of a model on a split (default val) by box AP50 under the mAP
protocol's decoding (potamoi_ref/calibrate.py), and prints the table. Export with it:

  /usr/bin/python3 tools/reference/calibrate_nms.py --checkpoint MODEL --data DS \\
      [--split val] [--cache DS_cache_256x448] [--json OUT.json]
  /usr/bin/python3 tools/reference/export.py --checkpoint MODEL --nms-iou T ...

MODEL is a training checkpoint (.pt) or an exported .safetensors file. One model pass; each
grid threshold then re-runs only the greedy NMS on the cached candidate boxes.
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import calibrate  # noqa: E402
from potamoi_ref.config import nested_params, nms_iou_threshold  # noqa: E402
from potamoi_ref.evaluate import EVAL_MAX_DET  # noqa: E402


def main(argv=None):
    opened = calibrate.open_with_candidates("calibrate_nms", __doc__, argv)
    if opened is None:
        return 1
    a, model, ds, candidates = opened
    t, table = calibrate.best_nms_threshold(candidates, max_det=EVAL_MAX_DET,
                                           nested=nested_params(model.cfg))
    current = nms_iou_threshold(model.cfg)
    print(f"{a.split}: {len(ds)} samples; NMS IoU  AP50  AP50-95  AR50-95")
    for row in table:
        mark = "  <- best" if row[0] == t else ("  <- the model's now" if row[0] == current else "")
        print(f"  {row[0]:.2f}  {100 * row[1]:.2f}  {100 * row[2]:.2f}  {100 * row[3]:.2f}{mark}")
    print(f"best NMS IoU threshold {t:.2f} (AP50 {100 * max(r[1] for r in table):.2f}; "
          f"the model's now: {current:.2f})")
    if a.json:
        calibrate.write_result(a.json, a.split, len(ds), t,
                               [dict(zip(("threshold", "ap50", "ap50_95", "ar50_95"), r)) for r in table])
    return 0


if __name__ == "__main__":
    sys.exit(main())

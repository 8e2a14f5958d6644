#!/usr/bin/python3
"""Picks the mask threshold of a model on a split (default val) by dataset-level mIoU on
the input-size masks (potamoi_ref/calibrate.py), and prints the table. Export with it:

  /usr/bin/python3 tools/reference/calibrate_mask.py --checkpoint RUN/best.pt --data DS \\
      [--split val] [--cache DS_cache_128x256] [--json OUT.json]
  /usr/bin/python3 tools/reference/export.py --checkpoint RUN/best.pt --mask-threshold T ...
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import calibrate  # noqa: E402


def main(argv=None):
    opened = calibrate.parse_and_open("calibrate_mask", __doc__, argv)
    if opened is None:
        return 1
    a, model, ds = opened
    fg, bg = calibrate.probability_histograms(model, ds, a.batch, log=calibrate.progress)
    t, table = calibrate.best_threshold(fg, bg)
    best = next(row for row in table if row[0] == t)
    print(f"{a.split}: {len(ds)} samples; threshold  mIoU  IoU_fg  IoU_bg")
    for row in table:
        mark = "  <- best" if row is best else ""
        print(f"  {row[0]:.2f}  {100 * row[1]:.2f}  {100 * row[2]:.2f}  {100 * row[3]:.2f}{mark}")
    argmax = calibrate.miou_at(fg, bg, 0.5)[0]
    print(f"best threshold {t:.2f} (mIoU {100 * best[1]:.2f}; "
          f"argmax 0.5: {100 * argmax:.2f})")
    if a.json:
        calibrate.write_result(a.json, a.split, len(ds), t,
                               [dict(zip(("threshold", "miou", "iou_fg", "iou_bg"), r)) for r in table])
    return 0


if __name__ == "__main__":
    sys.exit(main())

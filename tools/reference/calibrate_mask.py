#!/usr/bin/python3
"""Picks the mask threshold of a model on a split (default val) by dataset-level mIoU on
the input-size masks (potamoi_ref/calibrate.py), and prints the table. Export with it:

  /usr/bin/python3 tools/reference/calibrate_mask.py --checkpoint RUN/best.pt --data DS \\
      [--split val] [--cache DS_cache_128x256] [--json OUT.json]
  /usr/bin/python3 tools/reference/export.py --checkpoint RUN/best.pt --mask-threshold T ...
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from potamoi_ref import cache as C  # noqa: E402
from potamoi_ref import calibrate  # noqa: E402
from potamoi_ref import data as D  # noqa: E402
from potamoi_ref.evaluate import load_model_any  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", required=True, help="training checkpoint (.pt) or .safetensors")
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="val")
    p.add_argument("--cache", help="preprocessed-input cache (potamoi_ref/cache.py)")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--limit", type=int, default=0, help="only the first N samples")
    p.add_argument("--json", help="write {threshold, table} here")
    a = p.parse_args(argv)
    torch.set_num_threads(max(1, a.threads))
    if a.cache:
        C.install(a.cache, log=lambda s: print(s, file=sys.stderr, flush=True))
    try:
        model, tok = load_model_any(a.checkpoint)
        ids = D.read_split(a.data, a.split)
        ds = D.WaterVGDataset(a.data, a.split, model.cfg, tok, ids=ids[:a.limit] if a.limit else ids)
    except (D.DatasetError, ValueError, FileNotFoundError) as e:
        print(f"calibrate_mask: error: {e}", file=sys.stderr)
        return 1
    fg, bg = calibrate.probability_histograms(model, ds, a.batch,
                                              log=lambda s: print(s, file=sys.stderr, flush=True))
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
        with open(a.json, "w") as f:
            json.dump({"split": a.split, "samples": len(ds), "threshold": t,
                       "table": [dict(zip(("threshold", "miou", "iou_fg", "iou_bg"), r)) for r in table]},
                      f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

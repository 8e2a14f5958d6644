#!/usr/bin/python3
"""Picks the NMS IoU threshold of a model on a split (default val) by box AP50 under the mAP
protocol's decoding (potamoi_ref/calibrate.py), and prints the table. Export with it:

  /usr/bin/python3 tools/reference/calibrate_nms.py --checkpoint MODEL --data DS \\
      [--split val] [--cache DS_cache_256x448] [--json OUT.json]
  /usr/bin/python3 tools/reference/export.py --checkpoint MODEL --nms-iou T ...

MODEL is a training checkpoint (.pt) or an exported .safetensors file. One model pass; each
grid threshold then re-runs only the greedy NMS on the cached candidate boxes.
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
from potamoi_ref.config import nms_iou_threshold  # noqa: E402
from potamoi_ref.evaluate import EVAL_MAX_DET, EVAL_SCORE_THR, load_model_any  # noqa: E402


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
        print(f"calibrate_nms: error: {e}", file=sys.stderr)
        return 1
    candidates = calibrate.nms_candidates(model, ds, a.batch, EVAL_SCORE_THR,
                                          log=lambda s: print(s, file=sys.stderr, flush=True))
    t, table = calibrate.best_nms_threshold(candidates, max_det=EVAL_MAX_DET)
    current = nms_iou_threshold(model.cfg)
    print(f"{a.split}: {len(ds)} samples; NMS IoU  AP50  AP50-95  AR50-95")
    for row in table:
        mark = "  <- best" if row[0] == t else ("  <- the model's now" if row[0] == current else "")
        print(f"  {row[0]:.2f}  {100 * row[1]:.2f}  {100 * row[2]:.2f}  {100 * row[3]:.2f}{mark}")
    print(f"best NMS IoU threshold {t:.2f} (AP50 {100 * max(r[1] for r in table):.2f}; "
          f"the model's now: {current:.2f})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"split": a.split, "samples": len(ds), "threshold": t,
                       "table": [dict(zip(("threshold", "ap50", "ap50_95", "ar50_95"), r)) for r in table]},
                      f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

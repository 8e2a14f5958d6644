#!/usr/bin/python3
"""Train the reference Potamoi (docs/training.md).

  /usr/bin/python3 tools/reference/train.py --config nano --data DIR --epochs E --batch B \
      --out runs/X [--imgsz N] [--lr LR] [--resume] [--vision-only] [--threads N] [--seed S] \
      [--max-iters N]
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref.train import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

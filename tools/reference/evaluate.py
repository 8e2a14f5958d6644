#!/usr/bin/python3
"""Evaluate a Potamoi checkpoint / weight file, or score a predictions file (docs/training.md).

  /usr/bin/python3 tools/reference/evaluate.py --checkpoint runs/X/best.pt --data DIR --split test \
      [--out DIR] [--json]
  /usr/bin/python3 tools/reference/evaluate.py --predictions preds.jsonl --data DIR --split test
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref.evaluate import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

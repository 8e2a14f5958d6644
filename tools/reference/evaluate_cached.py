#!/usr/bin/python3
"""evaluate.py with the preprocessed-input cache (potamoi_ref/cache.py): the same CLI plus
`--cache DIR` (used only when the model's input size / resize match the cache).

  /usr/bin/python3 tools/reference/evaluate_cached.py --cache DATA/cache_128x256 <evaluate.py args>
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import cache as C  # noqa: E402
from potamoi_ref.evaluate import main  # noqa: E402
from train_cached import split_cache_arg  # noqa: E402

if __name__ == "__main__":
    cache_dir, rest = split_cache_arg(sys.argv[1:])
    if cache_dir:
        C.install(cache_dir, log=lambda s: print(s, file=sys.stderr, flush=True))
    sys.exit(main(rest))

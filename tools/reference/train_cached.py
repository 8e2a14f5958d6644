#!/usr/bin/python3
"""train.py with a preprocessed-input cache (potamoi_ref/cache.py): the same CLI plus
`--cache DIR`. Samples are read from the cache when its input size / resize match the
config (bit-identical items to potamoi_ref.data.WaterVGDataset), else from the files.

  /usr/bin/python3 tools/reference/train_cached.py --cache DATA/cache_128x256 <train.py args>
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import cache as C  # noqa: E402
from potamoi_ref.train import main  # noqa: E402


def split_cache_arg(argv):
    rest, cache_dir, i = [], None, 0
    while i < len(argv):
        if argv[i] == "--cache":
            cache_dir = argv[i + 1]
            i += 2
            continue
        if argv[i].startswith("--cache="):
            cache_dir = argv[i].split("=", 1)[1]
        else:
            rest.append(argv[i])
        i += 1
    return cache_dir, rest


if __name__ == "__main__":
    cache_dir, rest = split_cache_arg(sys.argv[1:])
    if cache_dir:
        C.install(cache_dir, log=lambda s: print(s, flush=True))
        print(f"using preprocessed cache {cache_dir}", flush=True)
    sys.exit(main(rest))

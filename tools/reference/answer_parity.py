#!/usr/bin/python3
"""The same model's answers from two implementations, prompt by prompt: the Python
reference's (`evaluate.py --checkpoint M --limit N`) against the daemon's (`potamoi-client
eval`, scripts/daemon-eval), on the prompts of the first file.

  /usr/bin/python3 tools/reference/answer_parity.py --reference REF.jsonl --candidate CXX.jsonl \
      [--json OUT]

Reports how many union masks are identical and the pixel counts of the others, how many
prompts got a different number of boxes, and the largest coordinate difference between
their boxes paired in score order (the shipping check in docs/model-card.md). A prompt
missing from the candidate file is an error.
"""

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402
from potamoi_ref.compare_cli import write_json_if_asked  # noqa: E402


def by_score(targets):
    return sorted(targets, key=lambda t: -t["score"])


def answer_parity(reference, candidate):
    """-> {"prompts", "masks_identical", "mask_pixel_diffs" [per differing prompt],
    "box_count_differs", "boxes", "max_box_diff_px", "max_score_diff"}."""
    r = {"prompts": 0, "masks_identical": 0, "mask_pixel_diffs": [], "box_count_differs": 0,
         "boxes": 0, "max_box_diff_px": 0.0, "max_score_diff": 0.0}
    for sid, a in reference.items():
        b = candidate.get(sid)
        if b is None:
            raise ValueError(f"prompt '{sid}' is missing from the candidate file")
        r["prompts"] += 1
        ma, mb = a.get("mask"), b.get("mask")
        pa = D.rle_decode(ma) if ma else None
        pb = D.rle_decode(mb) if mb else None
        if pa is None and pb is None:
            diff = 0
        elif pa is None or pb is None:  # a missing mask is all background
            diff = int(np.count_nonzero(pb if pa is None else pa))
        else:
            diff = int(np.count_nonzero(pa != pb))
        if diff == 0:
            r["masks_identical"] += 1
        else:
            r["mask_pixel_diffs"].append(diff)
        ta, tb = by_score(a["targets"]), by_score(b["targets"])
        r["box_count_differs"] += len(ta) != len(tb)
        for x, y in zip(ta, tb):
            r["boxes"] += 1
            r["max_box_diff_px"] = max(r["max_box_diff_px"],
                                       float(np.abs(np.subtract(x["box"], y["box"])).max()))
            r["max_score_diff"] = max(r["max_score_diff"], abs(x["score"] - y["score"]))
    return r


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--reference", required=True)
    p.add_argument("--candidate", required=True)
    p.add_argument("--json")
    a = p.parse_args(argv)
    r = answer_parity(M.read_predictions(a.reference), M.read_predictions(a.candidate))
    print(f"{r['prompts']} prompts: {r['masks_identical']} masks identical"
          + (f", the others {r['mask_pixel_diffs']} pixels apart" if r["mask_pixel_diffs"] else "")
          + f"; {r['boxes']} boxes within {r['max_box_diff_px']:.2g} px, scores within "
          f"{r['max_score_diff']:.2g}; {r['box_count_differs']} prompts with another box count")
    write_json_if_asked(a, r)
    return r


if __name__ == "__main__":
    main()

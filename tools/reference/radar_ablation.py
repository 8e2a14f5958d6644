#!/usr/bin/python3
"""Does a model use the radar? Score it on a dataset and on a copy without radar points,
then compare the two prediction files prompt by prompt (docs/model-card.md, "The radar is
not used").

  /usr/bin/python3 tools/reference/radar_ablation.py strip --data DS --out DS-noradar
  (potamoi-client eval on both sets with the same daemon)
  /usr/bin/python3 tools/reference/radar_ablation.py compare \
      --predictions WITH.jsonl --predictions WITHOUT.jsonl [--json OUT]

`strip` links every part of DS into OUT except `radar/`, where each CSV keeps only its
header: the loaders read an empty point cloud, so the radar maps are all zero.
`compare` reports, over the prompts of the first file, how often the top box stays put
(within 0.5 px; prompts without a box in either file are counted apart), how much the scores of boxes that stay put change, and how many union
masks change and by how many pixels.
`magnitudes` runs the reference model (an export or a checkpoint) on the first N samples
of a split and prints, at each fused stage, the RMS of what ARW adds to the image
features beside the RMS of those features: a ratio near 1e-4 means the radar cannot
matter, whatever the training did.

  /usr/bin/python3 tools/reference/radar_ablation.py magnitudes --model M.safetensors \
      --data DS [--split test] [--n 16]
"""

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from potamoi_ref import data as D  # noqa: E402
from potamoi_ref import metrics as M  # noqa: E402

SAME_BOX_PX = 0.5


def strip_radar(src, out):
    """Writes OUT: symlinks to SRC's entries, radar/*.csv reduced to their header line.
    Returns the number of radar files written."""
    src, out = os.path.abspath(src), os.path.abspath(out)
    radar_dir = os.path.join(src, "radar")
    if not os.path.isdir(radar_dir):
        raise FileNotFoundError(f"{radar_dir}: no radar folder (not a WaterVG-format dataset?)")
    os.makedirs(os.path.join(out, "radar"), exist_ok=True)
    for name in os.listdir(src):
        link = os.path.join(out, name)
        if name != "radar" and not os.path.lexists(link):
            os.symlink(os.path.join(src, name), link)
    n = 0
    for name in sorted(os.listdir(radar_dir)):
        if not name.endswith(".csv"):
            continue
        with open(os.path.join(radar_dir, name)) as f:
            header = f.readline()
        with open(os.path.join(out, "radar", name), "w") as f:
            f.write(header if header.endswith("\n") else header + "\n")
        n += 1
    return n


def same_box(a, b):
    return max(abs(x - y) for x, y in zip(a["box"], b["box"])) < SAME_BOX_PX


def compare(with_radar, without_radar):
    """Per-prompt differences between two predictions dicts (metrics.read_predictions)."""
    prompts = top_same = no_box = masks_changed = 0
    score_diffs, pixel_diffs = [], []
    for sid, a in with_radar.items():
        b = without_radar.get(sid)
        if b is None:
            raise ValueError(f"prompt '{sid}' is missing from the second file")
        prompts += 1
        ta, tb = a["targets"], b["targets"]
        if not ta and not tb:
            no_box += 1
        elif ta and tb and same_box(ta[0], tb[0]):
            top_same += 1
        for x, y in zip(ta, tb):
            if same_box(x, y):
                score_diffs.append(abs(x["score"] - y["score"]))
        ma, mb = a.get("mask"), b.get("mask")
        if ma and mb and ma != mb:
            masks_changed += 1
            pixel_diffs.append(int(np.count_nonzero(D.rle_decode(ma) != D.rle_decode(mb))))
    q = (lambda v, f: float(np.quantile(v, f)) if v else None)
    return {"prompts": prompts, "top_box_same": top_same, "no_box_either": no_box,
            "score_diff": {"boxes": len(score_diffs), "median": q(score_diffs, 0.5),
                           "p99": q(score_diffs, 0.99), "max": max(score_diffs, default=None)},
            "masks_changed": masks_changed,
            "mask_pixels_changed": {"median": q(pixel_diffs, 0.5), "max": max(pixel_diffs, default=None)}}


def format_comparison(r):
    s, m = r["score_diff"], r["mask_pixels_changed"]
    lines = [f"{r['prompts']} prompts; top box the same (within {SAME_BOX_PX} px) in {r['top_box_same']}"
             + (f"; no box with or without radar in {r['no_box_either']}" if r["no_box_either"] else "")]
    if s["boxes"]:
        lines.append(f"score change of {s['boxes']} boxes that stay: median {s['median']:.1e}, "
                     f"99th percentile {s['p99']:.1e}, max {s['max']:.1e}")
    lines.append(f"union masks changed: {r['masks_changed']}"
                 + (f" (pixels: median {m['median']:.0f}, max {m['max']})" if r["masks_changed"] else ""))
    return "\n".join(lines)


def arw_magnitudes(model, tokenizer, root, split, n):
    """{stage: (RMS of ARW's output, RMS of the image features it is added to)} over the
    first n samples of the split, one batch."""
    import torch

    from potamoi_ref.infer import FUSED_STAGES
    from potamoi_ref.train import model_inputs
    if model.cfg["vision_only"]:
        raise ValueError("a vision-only model has no radar branch")
    ds = D.WaterVGDataset(root, split, model.cfg, tokenizer)
    batch = D.collate([ds[i] for i in range(min(n, len(ds)))])
    with torch.no_grad():
        taps, _ = model.eval().forward_debug(*model_inputs(batch, "cpu"))
    rms = (lambda x: float(x.pow(2).mean().sqrt()))
    return {i: (rms(taps[f"rad.arw{i}"]), rms(taps[f"img.stage{i}"])) for i in FUSED_STAGES}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("strip", help="a copy of a dataset without radar points")
    s.add_argument("--data", required=True)
    s.add_argument("--out", required=True)
    c = sub.add_parser("compare", help="two prediction files, prompt by prompt")
    c.add_argument("--predictions", action="append", required=True, help="with, then without radar")
    c.add_argument("--json")
    g = sub.add_parser("magnitudes", help="RMS of ARW's output against the image features")
    g.add_argument("--model", required=True, help="an export (.safetensors) or a checkpoint (.pt)")
    g.add_argument("--data", required=True)
    g.add_argument("--split", default="test")
    g.add_argument("--n", type=int, default=16)
    a = p.parse_args(argv)
    if a.cmd == "magnitudes":
        from potamoi_ref.evaluate import load_model_any
        model, tok = load_model_any(a.model)
        for i, (arw, img) in arw_magnitudes(model, tok, a.data, a.split, a.n).items():
            print(f"stage {i}: ARW output RMS {arw:.2e}, image features RMS {img:.2e}, ratio {arw / img:.1e}")
        return 0
    if a.cmd == "strip":
        print(f"{strip_radar(a.data, a.out)} radar files written to {a.out}/radar")
        return 0
    if len(a.predictions) != 2:
        p.error("compare: give --predictions twice (with radar, then without)")
    r = compare(*(M.read_predictions(x) for x in a.predictions))
    print(format_comparison(r))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(r, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Export a Potamoi model to one potamoi-1 .safetensors file (see docs/model-format.md).

  /usr/bin/python3 tools/reference/export.py --config NAME|--checkpoint CKPT [--random-init --seed S] \
      [--tokenizer SPM.model] --out model.safetensors [--fp16] [--version V] \
      [--mask-threshold T] [--nms-iou T]

--checkpoint also takes an exported .safetensors file: its weights and tokenizer are written
again with the config changes asked for (e.g. a recalibrated --nms-iou), tensors unchanged
(an F16 file stays F16 without --fp16).

--random-init: randomly initialised model with randomised BN statistics and layer scales
(non-degenerate; for daemon tests). Without --tokenizer a small SentencePiece model is trained
on the built-in waterway prompts.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from potamoi_ref.checkpoint import export_inference, load_checkpoint, load_inference  # noqa: E402
from potamoi_ref.config import (COLOR_CHECK_DEFAULTS, COUNT_CHECK_DEFAULTS,  # noqa: E402
                                POSITION_CHECK_DEFAULTS, RADAR_CHECK_DEFAULTS, load_config,
                                validate_config)
from potamoi_ref.model import Potamoi, randomize_for_testing_  # noqa: E402
from potamoi_ref.safetensors_io import stored_dtypes  # noqa: E402
from potamoi_ref.tokenizer import Tokenizer, default_tokenizer_bytes  # noqa: E402


def build_random(cfg, seed):
    torch.manual_seed(seed)
    return randomize_for_testing_(Potamoi(cfg), seed).eval()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--config", help="configuration name or JSON path")
    src.add_argument("--checkpoint", help="training checkpoint (.pt) with config and model")
    ap.add_argument("--random-init", action="store_true", help="random weights (with --config)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tokenizer", help="SentencePiece .model file")
    ap.add_argument("--out", required=True)
    ap.add_argument("--fp16", action="store_true", help="store float tensors as F16")
    ap.add_argument("--version", help="model version string for the metadata")
    ap.add_argument("--mask-threshold", type=float,
                    help="foreground-probability threshold of the mask, stored in the config "
                         "(res_head.mask_threshold; default: the checkpoint's, else 0.5 = argmax); "
                         "tools/reference/calibrate_mask.py picks one on a validation split")
    ap.add_argument("--nms-iou", type=float,
                    help="NMS IoU threshold requests get when they name none, stored in the config "
                         "(rec_head.nms_iou_threshold; default: the checkpoint's, else 0.7); "
                         "tools/reference/calibrate_nms.py picks one on a validation split")
    ap.add_argument("--score-threshold", type=float,
                    help="score threshold requests get when they name none, stored in the config "
                         "(rec_head.score_threshold; default: the checkpoint's, else 0.25); "
                         "tools/reference/calibrate_score.py picks one on a validation split")
    # The daemon's prompt checks: (option, config prefix, keys and defaults, its mirror).
    checks = (("radar", "radar_", RADAR_CHECK_DEFAULTS, "radar_check.py"),
              ("position", "position_", POSITION_CHECK_DEFAULTS, "position_check.py"),
              ("color", "color_", COLOR_CHECK_DEFAULTS, "color_check.py"),
              ("count", "count_", COUNT_CHECK_DEFAULTS, "count_check.py"))
    for name, prefix, known, mirror in checks:
        ap.add_argument(f"--{name}-check", nargs="+", metavar="KEY=VALUE", default=[],
                        help=f"the daemon's {name} check values, stored in the config as "
                             f"rec_head.{prefix}KEY (KEY: {', '.join(known)}; default: the "
                             f"checkpoint's, else the engine's); tools/reference/{mirror} "
                             "--sweep picks them on a validation set")
    a = ap.parse_args(argv)
    check_values = {}  # config key in rec_head -> value
    for name, prefix, known, _ in checks:
        option = f"--{name}-check"
        for item in getattr(a, f"{name}_check"):
            key, _, value = item.partition("=")
            try:
                if key not in known:
                    raise ValueError(f"unknown key '{key}'")
                check_values[prefix + key] = float(value)
            except ValueError as e:
                ap.error(f"{option} {item}: {e} (expected KEY=VALUE, KEY one of "
                         f"{', '.join(known)})")
    torch.set_num_threads(max(1, min(2, torch.get_num_threads())))

    fp16 = a.fp16
    if a.checkpoint and a.checkpoint.endswith(".safetensors"):
        model, meta, tok_bytes = load_inference(a.checkpoint)
        ck = {"tokenizer": tok_bytes}
        fp16 = fp16 or "F16" in stored_dtypes(a.checkpoint)  # written back as it was stored
        version = a.version or str(meta.get("version", os.path.basename(a.checkpoint)))
    elif a.checkpoint:
        model, ck = load_checkpoint(a.checkpoint)
        version = a.version or str(ck.get("version", os.path.basename(a.checkpoint)))
    else:
        if not a.random_init:
            ap.error("--config needs --random-init (or use --checkpoint)")
        model = build_random(load_config(a.config), a.seed)
        version = a.version or f"random-seed{a.seed}"
    cfg = model.cfg
    if a.mask_threshold is not None:
        cfg["res_head"]["mask_threshold"] = a.mask_threshold
    if a.nms_iou is not None:
        cfg["rec_head"]["nms_iou_threshold"] = a.nms_iou
    if a.score_threshold is not None:
        cfg["rec_head"]["score_threshold"] = a.score_threshold
    cfg["rec_head"].update(check_values)
    if check_values or any(v is not None for v in (a.mask_threshold, a.nms_iou, a.score_threshold)):
        try:
            validate_config(cfg)
        except ValueError as e:
            ap.error(str(e))
    if a.tokenizer:
        with open(a.tokenizer, "rb") as f:
            tok = f.read()
    elif a.checkpoint and ck.get("tokenizer"):
        tok = bytes(ck["tokenizer"])  # training checkpoints carry their tokenizer
    elif a.random_init:
        tok = default_tokenizer_bytes(min(cfg["text_encoder"]["vocab_size"], 1000))
    else:
        ap.error("--tokenizer is required: this checkpoint carries no tokenizer")
    n_vocab = Tokenizer(tok).vocab_size
    if n_vocab > cfg["text_encoder"]["vocab_size"]:
        ap.error(f"tokenizer has {n_vocab} pieces but the config's vocab_size is {cfg['text_encoder']['vocab_size']}")
    export_inference(model, a.out, tok, version, fp16=fp16)
    print(f"wrote {a.out} ({os.path.getsize(a.out)} bytes, config {cfg['name']}, version {version})")


if __name__ == "__main__":
    main()
